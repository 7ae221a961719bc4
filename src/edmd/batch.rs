//! A scene run in memory for sweeps: no files, O(blocks) memory for the averages. Samples by the
//! same loop as `run::run_scene` (`sample`, at k T / samples_per_period); averages over samples
//! at t ≥ warm-up; standard errors from block averages of the contrast series.
use super::observe::{contrast, mode1_amplitude, n_strips, random_contrast, strip_profile};
use super::sample::{sample_loop, sample_time, End, Measured, Sampling};
use super::scene::Scene;
use super::system::{Counts, System};
use crate::error::Result;
use crate::impact::Solver;
use crate::with_solver;
use std::convert::Infallible;
use std::time::Instant;

/// What to collect besides the averages.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchOpts {
    /// Blocks of consecutive averaged samples for the standard error (≥ 2).
    pub blocks: usize,
    /// Also measure the contrast of strips along y (width `run.strip_width`).
    pub y_strips: bool,
    /// Keep every sample (time, contrasts, energies) in `BatchResult::series`.
    pub keep_series: bool,
    /// Keep top views: Some(m) every m samples and at the last (Some(0): the last only).
    pub snapshots: Option<u64>,
    /// Stop once this many events were taken (the run is then `truncated`).
    pub max_events: Option<u64>,
    /// Run on past `run.periods`, up to this time, until the contrast has converged: the run
    /// length doubles (the warm-up growing in proportion) while the means of c over the first
    /// and second halves of the averaging window differ by more than two standard errors.
    pub max_periods: Option<f64>,
    /// Placements averaged for the contrast of random placements (`c_rand`; 0: not computed).
    pub random_samples: u64,
}

impl Default for BatchOpts {
    fn default() -> Self {
        BatchOpts {
            blocks: 10,
            y_strips: false,
            keep_series: false,
            snapshots: None,
            max_events: None,
            max_periods: None,
            random_samples: 0,
        }
    }
}

/// Mean of a sample series and its standard error from `blocks` block means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    pub mean: f64,
    /// sd(block means)/√blocks; NaN with fewer than two blocks.
    pub se: f64,
    pub blocks: usize,
}

/// One sample instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// time in periods (sawtooth: internal time units)
    pub t: f64,
    pub c: f64,
    /// contrast of strips along y (NaN unless `y_strips`)
    pub cy: f64,
    pub e_h: f64,
    pub e_v: f64,
    pub e_rot: f64,
    pub events: u64,
}

/// A top view at a sample: (x, y, below mid-height) per grain.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    pub k: u64,
    pub t: f64,
    pub c: f64,
    pub discs: Vec<(f64, f64, bool)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BatchResult {
    /// samples taken (fewer than periods · samples_per_period + 1 when truncated)
    pub samples: u64,
    /// samples averaged: those at t ≥ warm-up; for a run truncated before the warm-up ended,
    /// the last half of the samples taken
    pub averaged: u64,
    /// time of the last sample (periods; sawtooth: time units)
    pub t_end: f64,
    /// stopped by `max_events`, or by a stall
    pub truncated: bool,
    /// why simulated time stopped advancing, if it did ([`super::Stall::describe`])
    pub stall: Option<String>,
    pub c: Stat,
    pub cy: Option<Stat>,
    /// contrast for each of `observe::STRIP_WIDTHS`
    pub c_widths: [Stat; 4],
    /// first Fourier amplitude a₁ of the density along x (`observe::mode1_sq`) and its s.e.
    pub a1: f64,
    pub a1_se: f64,
    /// mean contrast of random placements of the same N (NaN unless `random_samples` > 0)
    pub c_rand: f64,
    /// the halves of the averaging window agree within two standard errors
    pub converged: bool,
    /// the averaging window's start (periods; sawtooth: time units)
    pub t_avg_from: f64,
    /// energies per grain (mgσ) averaged over the averaging window
    pub e_h: f64,
    pub e_v: f64,
    pub e_rot: f64,
    pub counts: Counts,
    /// wall time of the run
    pub seconds: f64,
    /// CPU time of the thread that ran it (Linux schedstat; NaN elsewhere)
    pub cpu_seconds: f64,
    pub series: Vec<Sample>,
    pub snapshots: Vec<Snapshot>,
}

/// Block accumulator over a window of `m` samples known in advance.
struct Blocks {
    m: u64,
    j: u64,
    sum: Vec<f64>,
    cnt: Vec<u64>,
    total: f64,
}

impl Blocks {
    fn new(m: u64, b: usize) -> Self {
        let b = (b as u64).min(m).max(1) as usize;
        Blocks { m, j: 0, sum: vec![0.0; b], cnt: vec![0; b], total: 0.0 }
    }
    fn push(&mut self, x: f64) {
        let b = ((self.j * self.sum.len() as u64) / self.m.max(1)) as usize;
        let b = b.min(self.sum.len() - 1);
        self.sum[b] += x;
        self.cnt[b] += 1;
        self.total += x;
        self.j += 1;
    }
    fn stat(&self) -> Stat {
        let n = self.j.max(1) as f64;
        let mean = if self.j > 0 { self.total / n } else { f64::NAN };
        let means: Vec<f64> =
            self.sum.iter().zip(&self.cnt).filter(|(_, c)| **c > 0).map(|(s, c)| s / *c as f64).collect();
        let b = means.len();
        let se = if b >= 2 {
            let mb = means.iter().sum::<f64>() / b as f64;
            let var = means.iter().map(|x| (x - mb) * (x - mb)).sum::<f64>() / (b - 1) as f64;
            (var / b as f64).sqrt()
        } else {
            f64::NAN
        };
        Stat { mean, se, blocks: b }
    }
}

/// Run a validated scene from its initial state for `run.periods`, averaging after
/// `run.warmup`.
pub fn run(sc: &Scene, opts: &BatchOpts) -> Result<BatchResult> {
    run_observed(sc, opts, &|_, _, _| {})
}

/// As [`run`], calling `observe(k, last k, events so far)` after every sample.
pub fn run_observed(sc: &Scene, opts: &BatchOpts, observe: &(dyn Fn(u64, u64, u64) + Sync)) -> Result<BatchResult> {
    let st = super::start(sc)?;
    with_solver!(st.solver, s => {
        let sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        Ok(drive(sys, sc, opts, observe))
    })
}

/// CPU time consumed so far by the calling thread (s), from /proc/thread-self/schedstat.
pub fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn drive<S: Solver>(
    mut sys: System<S>,
    sc: &Scene,
    opts: &BatchOpts,
    observe: &(dyn Fn(u64, u64, u64) + Sync),
) -> BatchResult {
    let clock = Instant::now();
    let cpu0 = thread_cpu_seconds();
    let r = &sc.run;
    let period = sys.period();
    let spp = r.samples_per_period as u64;
    let tp = |k: u64| sample_time(k, spp, period).periods(period);
    let (lx, ly) = (sc.bx.lx, sc.bx.ly);
    let nsx = n_strips(lx, r.strip_width);
    let nsy = n_strips(ly, r.strip_width);
    // the run's length and warm-up, which grow while the contrast has not converged
    let (mut periods, mut warmup) = (r.periods, r.warmup);
    let max_periods = opts.max_periods.unwrap_or(r.periods).max(r.periods);
    let mut total = (periods * spp as f64).round() as u64;
    // per sample: c, cy, e_h, e_v, e_rot, c by width (4), first-mode estimate
    let mut rows: Vec<[f64; 10]> = Vec::with_capacity(total as usize + 1);
    let mut series = Vec::new();
    let mut snapshots = Vec::new();
    let mut ys = Vec::with_capacity(sys.n());
    let ev0 = sys.counts.events;
    let mut truncated = false;
    let mut stall = None;
    let mut k = 0u64;
    let (from, converged) = loop {
        let how = Sampling {
            spp,
            lx,
            ly,
            ns: nsx,
            max_events: opts.max_events.map(|m| m.saturating_sub(sys.counts.events - ev0)),
        };
        let end = sample_loop(&mut sys, k, total, &how, |sys, smp| -> std::result::Result<bool, Infallible> {
            let Measured { k, t, snap, c, e, c_widths: cw, a1_sq: m1, .. } = smp;
            let cy = if opts.y_strips {
                ys.clear();
                ys.extend(snap.iter().map(|s| s.0[1]));
                contrast(&strip_profile(&ys, ly, lx, nsy))
            } else {
                f64::NAN
            };
            rows.push([c, cy, e.horizontal, e.vertical, e.rotational, cw[0], cw[1], cw[2], cw[3], m1]);
            let t_rep = tp(k);
            if opts.keep_series {
                series.push(Sample {
                    t: t_rep,
                    c,
                    cy,
                    e_h: e.horizontal,
                    e_v: e.vertical,
                    e_rot: e.rotational,
                    events: sys.counts.events,
                });
            }
            if opts.snapshots.is_some_and(|m| k == total || (m > 0 && k % m == 0)) {
                let off = sys.wall_offset(t);
                let discs = snap.iter().map(|s| (s.0[0], s.0[1], s.0[2] < off)).collect();
                snapshots.push(Snapshot { k, t: t_rep, c, discs });
            }
            observe(k, total, sys.counts.events);
            Ok(true)
        });
        match end {
            Ok(End::Done | End::Stopped) | Err(_) => {}
            Ok(End::Budget) => truncated = true,
            Ok(End::Stalled(st)) => {
                truncated = true;
                stall = Some(st.describe(period));
            }
        }
        k = rows.len() as u64;
        let taken = rows.len() as u64;
        let k0 = first_at_or_after(warmup, spp, total, &tp);
        // the averaging window
        let from = if taken > k0 || !truncated { k0.min(taken) } else { taken / 2 };
        let win: Vec<f64> = rows[from as usize..].iter().map(|q| q[0]).collect();
        let converged = halves_agree(&win, opts.blocks);
        if converged || truncated || periods >= max_periods {
            break (from, converged);
        }
        // not converged: double the run (at most to max_periods), the warm-up in proportion
        let longer = (2.0 * periods).min(max_periods);
        warmup *= longer / periods;
        periods = longer;
        total = (periods * spp as f64).round() as u64;
        // the last sample of the shorter run was snapshotted as the last; keep it
    };
    let taken = rows.len() as u64;
    let win = &rows[from as usize..];
    let m = win.len() as u64;
    let stat_of = |j: usize| {
        let mut b = Blocks::new(m, opts.blocks);
        for q in win {
            b.push(q[j]);
        }
        b.stat()
    };
    let (mut eh, mut ev, mut er) = (0.0, 0.0, 0.0);
    for q in win {
        eh += q[2];
        ev += q[3];
        er += q[4];
    }
    let mf = (m.max(1)) as f64;
    let nan_if_empty = |x: f64| if m > 0 { x / mf } else { f64::NAN };
    let m1 = stat_of(9);
    let (a1, a1_se) = if m > 0 { mode1_amplitude(m1.mean, m1.se) } else { (f64::NAN, f64::NAN) };
    let c_rand = if opts.random_samples > 0 { random_contrast_cached(sc, opts.random_samples) } else { f64::NAN };
    BatchResult {
        samples: taken,
        averaged: m,
        t_end: if taken > 0 { tp(taken - 1) } else { f64::NAN },
        truncated,
        stall,
        c: stat_of(0),
        cy: opts.y_strips.then(|| stat_of(1)),
        c_widths: [stat_of(5), stat_of(6), stat_of(7), stat_of(8)],
        a1,
        a1_se,
        c_rand,
        converged,
        t_avg_from: if (from as usize) < rows.len() { tp(from) } else { f64::NAN },
        e_h: nan_if_empty(eh),
        e_v: nan_if_empty(ev),
        e_rot: nan_if_empty(er),
        counts: sys.counts,
        seconds: clock.elapsed().as_secs_f64(),
        cpu_seconds: match (cpu0, thread_cpu_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        },
        series,
        snapshots,
    }
}

/// The smallest sample index k ≤ total + 1 with t_k ≥ `warmup`.
fn first_at_or_after(warmup: f64, spp: u64, total: u64, tp: &dyn Fn(u64) -> f64) -> u64 {
    let mut k0 = ((warmup * spp as f64).ceil() as u64).min(total + 1);
    while k0 > 0 && tp(k0 - 1) >= warmup {
        k0 -= 1;
    }
    while k0 <= total && tp(k0) < warmup {
        k0 += 1;
    }
    k0
}

/// The means of the first and second halves of `w` differ by at most two standard errors
/// of their difference (each half's s.e. from half the blocks, at least two); a window too
/// short for two blocks per half never counts as converged.
pub fn halves_agree(w: &[f64], blocks: usize) -> bool {
    let h = w.len() / 2;
    if h < 2 {
        return false;
    }
    let half = |x: &[f64]| {
        let mut b = Blocks::new(x.len() as u64, (blocks / 2).max(2));
        for &v in x {
            b.push(v);
        }
        b.stat()
    };
    let (a, b) = (half(&w[..h]), half(&w[w.len() - h..]));
    if !(a.se.is_finite() && b.se.is_finite()) {
        return false;
    }
    (a.mean - b.mean).abs() <= 2.0 * (a.se * a.se + b.se * b.se).sqrt()
}

/// [`random_contrast`] for a scene's N, box and strip width, computed once per process for
/// each distinct set (it depends on nothing else, so the cache cannot change a result).
fn random_contrast_cached(sc: &Scene, samples: u64) -> f64 {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<[u64; 6], f64>>> = OnceLock::new();
    let d = 0.5 * (sc.bx.height - 1.0);
    let key = [
        sc.grains.n as u64,
        sc.bx.lx.to_bits(),
        sc.bx.ly.to_bits(),
        d.to_bits(),
        sc.run.strip_width.to_bits(),
        samples,
    ];
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(&c) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return c;
    }
    let c = random_contrast(sc.grains.n, sc.bx.lx, sc.bx.ly, d, sc.run.strip_width, samples).map_or(f64::NAN, |x| x.0);
    cache.lock().unwrap_or_else(|e| e.into_inner()).insert(key, c);
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn blocks_split_the_window_and_give_the_standard_error() {
        let mut b = Blocks::new(10, 5);
        for x in [1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 4.0, 4.0, 5.0, 5.0] {
            b.push(x);
        }
        let s = b.stat();
        assert_eq!(s.blocks, 5);
        assert!((s.mean - 3.0).abs() < 1e-15);
        // block means 1..5: sd = √2.5, se = √(2.5/5)
        assert!((s.se - 0.5f64.sqrt()).abs() < 1e-15);
        // halves of a flat noisy series agree; of a drifting one they do not
        let flat: Vec<f64> = (0..200).map(|j| ((j * 7919) % 13) as f64 / 13.0).collect();
        assert!(halves_agree(&flat, 10));
        let drift: Vec<f64> = flat.iter().enumerate().map(|(j, x)| x + j as f64 / 50.0).collect();
        assert!(!halves_agree(&drift, 10));
        assert!(!halves_agree(&[1.0, 1.0, 1.0], 10), "too short for two blocks a half");
        let mut one = Blocks::new(1, 10);
        one.push(0.3);
        assert_eq!(one.stat().blocks, 1);
        assert!(one.stat().se.is_nan());
    }
}
