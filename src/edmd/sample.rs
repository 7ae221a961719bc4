//! The sampling loop of a scene run, shared by the run with outputs (`run`) and the one in
//! memory (`batch`): the sample instants k T / samples_per_period, the run up to each, and what
//! is measured there.
use super::observe::{contrast, contrasts_by_width, energies, mode1_sq, strip_profile, Energies};
use super::system::{Stall, System};
use crate::impact::Solver;
use crate::time::PhaseTime;

/// Sample instant k: k T / spp (without a period: k / spp time units).
pub fn sample_time(k: u64, spp: u64, period: f64) -> PhaseTime {
    if period.is_finite() {
        PhaseTime { n: (k / spp) as i64, tau: (k % spp) as f64 * period / spp as f64 }
    } else {
        PhaseTime { n: 0, tau: k as f64 / spp as f64 }
    }
}

/// What is measured at a sample instant.
pub struct Measured {
    pub k: u64,
    pub t: PhaseTime,
    /// per grain: lab position, velocity, spin at `t`
    pub snap: Vec<([f64; 3], [f64; 3], [f64; 3])>,
    /// areal density of the strips along x
    pub profile: Vec<f64>,
    /// contrast of `profile`
    pub c: f64,
    /// contrast for each of `observe::STRIP_WIDTHS`
    pub c_widths: [f64; 4],
    /// `observe::mode1_sq` of the x positions
    pub a1_sq: f64,
    pub e: Energies,
}

/// How a sampling loop ended.
pub enum End {
    /// Every sample was taken.
    Done,
    /// The consumer asked to stop after its last sample.
    Stopped,
    /// The event budget ran out before the next sample.
    Budget,
    /// Simulated time stopped advancing before the next sample.
    Stalled(Box<Stall>),
}

/// Strips and the event budget of a sampling loop.
pub struct Sampling {
    pub spp: u64,
    pub lx: f64,
    pub ly: f64,
    /// strips along x
    pub ns: usize,
    /// events this loop may take (None: no limit)
    pub max_events: Option<u64>,
}

/// Run `sys` to the sample instants `from..=to`, measure each and hand it to `at`, which
/// returns whether to go on.
pub fn sample_loop<S: Solver, E>(
    sys: &mut System<S>,
    from: u64,
    to: u64,
    how: &Sampling,
    mut at: impl FnMut(&mut System<S>, Measured) -> Result<bool, E>,
) -> Result<End, E> {
    let period = sys.period();
    let ev0 = sys.counts.events;
    for k in from..=to {
        let t = sample_time(k, how.spp, period);
        let left = how.max_events.map_or(u64::MAX, |m| m.saturating_sub(sys.counts.events - ev0));
        match sys.run_checked(t, left) {
            Ok(n) if left > 0 && n < left => {}
            Ok(_) => return Ok(End::Budget),
            Err(st) => return Ok(End::Stalled(st)),
        }
        // each sample interval is checked on its own, so that a run resumed from a checkpoint
        // (written at a sample instant) stops where the unbroken run does
        sys.restart_checks();
        let snap = sys.snapshot(t);
        let xs: Vec<f64> = snap.iter().map(|s| s.0[0]).collect();
        let profile = strip_profile(&xs, how.lx, how.ly, how.ns);
        let c = contrast(&profile);
        let c_widths = contrasts_by_width(&xs, how.lx, how.ly);
        let a1_sq = mode1_sq(&xs, how.lx);
        let v: Vec<[f64; 3]> = snap.iter().map(|s| s.1).collect();
        let w: Vec<[f64; 3]> = snap.iter().map(|s| s.2).collect();
        let e = energies(&v, &w);
        if !at(sys, Measured { k, t, snap, profile, c, c_widths, a1_sq, e })? {
            return Ok(End::Stopped);
        }
    }
    Ok(End::Done)
}
