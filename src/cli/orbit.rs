//! `shallowbox orbit`: the impact sequence of one grain as CSV.
use super::args::DriveArgs;
use clap::Args;
use shallowbox::error::{check_range, Error, Result};
use shallowbox::impact::Solver;
use shallowbox::map::{Bouncer, Event};
use shallowbox::output::Sink;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct OrbitArgs {
    #[command(flatten)]
    pub drive: DriveArgs,
    /// Centre height above the box's mid-plane at t = 0 (σ), in [−(h−1)/2, (h−1)/2].
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub z0: f64,
    /// Lab-frame velocity at t = 0 (√(gσ)).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub v0: f64,
    /// Impacts discarded before recording.
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    pub skip: u64,
    /// Impacts recorded.
    #[arg(long, default_value_t = 100, allow_hyphen_values = true)]
    pub impacts: u64,
    /// Output CSV (default stdout); written to FILE.partial and renamed when complete.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub const HEADER: &str = "n,t,phase,wall,z,v_in,v_out,wall_v";

pub fn run(a: &OrbitArgs) -> Result<()> {
    let setup = a.drive.setup()?;
    // 10⁹ impacts is minutes of work, far beyond any transient (the longest seen is 10⁵)
    if a.skip > 1_000_000_000 {
        return Err(Error::range("--skip", a.skip, "[0, 1e9]"));
    }
    if a.impacts == 0 {
        return Err(Error::range("--impacts", 0, "[1, 2^64)"));
    }
    // ten times the fastest wall allowed (ζ ≤ 1e3)
    check_range("--v0", a.v0, -1e4, false, 1e4, false)?;
    let d = 0.5 * (setup.height - 1.0);
    if !(a.z0 >= -d && a.z0 <= d) {
        return Err(Error::range("--z0", a.z0, &z0_range(d)));
    }
    let any = setup.solver();
    if let Some(p) = &a.out {
        shallowbox::output::check_target("--out", p)?;
    }
    let mut sink = Sink::open(a.out.as_deref())?;
    let note = with_solver!(&any, s => write_orbit(s.clone(), setup.rn, a, sink.writer()))?;
    sink.finish()?;
    if let Some(n) = note {
        say!("{n}");
    }
    Ok(())
}

/// Stream the orbit; returns a note for stderr when the grain ends stuck or idle.
fn write_orbit<S: Solver>(s: S, rn: f64, a: &OrbitArgs, w: &mut dyn Write) -> Result<Option<String>> {
    let d = s.column().d;
    if !(a.z0 >= -d && a.z0 <= d) {
        return Err(Error::range("--z0", a.z0, &z0_range(d)));
    }
    // z0 is measured from the box's mid-plane at t = 0, i.e. it is the wall-frame height
    let off = s.wall_offset(0.0);
    let st = s.state_at(PhaseTime::ZERO, a.z0 + off, a.v0);
    let period = s.period();
    let mut b = Bouncer::new(s, rn, st);
    let io = |e: std::io::Error| shallowbox::output::write_error("output", e);
    writeln!(w, "{HEADER}").map_err(io)?;
    let mut n: u64 = 0;
    let end = a.skip.saturating_add(a.impacts);
    let mut note = None;
    let fmt_t = |t: &PhaseTime| -> (f64, String) {
        if period.is_finite() {
            (t.periods(period), format!("{}", t.phase(period)))
        } else {
            (t.tau, String::new())
        }
    };
    while n < end {
        let Some(ev) = b.next() else { break };
        let (t, side, tag, v_in, v_out, wall_v) = match ev {
            Event::Impact { side, t, u_in, u_out, wall_v, .. } => {
                n += 1;
                let base = b.solver.wall_velocity(t.tau);
                (t, side, "", u_in + base, u_out + base, wall_v)
            }
            Event::Stick { side, t } | Event::Release { side, t } | Event::StuckForever { side, t } => {
                let tag = match ev {
                    Event::Stick { .. } => "_stick",
                    Event::Release { .. } => "_release",
                    _ => "_stuck_forever",
                };
                let wv = b.solver.wall_velocity(t.tau);
                (t, side, tag, wv, wv, wv)
            }
            Event::Idle { t, periods } => {
                // (a drive without a period counts time units: `Event::Idle`)
                let unit = if period.is_finite() { "periods" } else { "time units" };
                note = Some(format!("note: no impact for {periods} {unit} after t = {}; stopping", t.periods(period)));
                break;
            }
        };
        if let Event::StuckForever { side, .. } = ev {
            note = Some(format!("note: the grain rides the {} wall for good (it never pushes the grain off); stopping after {n} impacts", side.name()));
        }
        if n <= a.skip {
            continue;
        }
        let z = side.normal() * -d + b.solver.wall_offset(t.tau);
        let (tp, ph) = fmt_t(&t);
        writeln!(w, "{n},{tp},{ph},{}{tag},{z},{v_in},{v_out},{wall_v}", side.name()).map_err(io)?;
        if note.is_some() {
            break;
        }
    }
    Ok(note)
}

/// The range of --z0 for half-gap d, d shown to 12 digits (the sum (h − σ)/2 rounds to
/// 0.41000000000000003 at h = 1.82).
fn z0_range(d: f64) -> String {
    let d = format!("{d:.12}").trim_end_matches('0').trim_end_matches('.').to_string();
    format!("[-{d}, {d}] (h − σ)/2 either side of the box's mid-plane")
}
