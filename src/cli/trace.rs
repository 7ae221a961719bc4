//! `shallowbox trace SPEC.toml`: the grain's height z(t) and both walls' contact levels over a
//! few periods after a transient, one panel per case (profile, β, …), from one initial condition.
use super::bifurcation::{overlay, padded_range, prefix_of, CurveSpec};
use clap::Args;
use serde::Deserialize;
use shallowbox::error::{check_range, Error, Result};
use shallowbox::impact::{Solver, VState};
use shallowbox::map::classify::{classify_from, ClassifyParams};
use shallowbox::map::spec::Fixed;
use shallowbox::map::{Bouncer, Event};
use shallowbox::output::with_ext;
use shallowbox::output::write_atomic;
use shallowbox::render::{xy_panels, Axis, Series, Style, XyPanel};
use shallowbox::spec_file::read_spec;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Side;
use shallowbox::with_solver;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct TraceArgs {
    /// Spec file (TOML): `[fixed]`, `[[cases]]`, transient, periods, samples, z0, v0.
    pub spec: PathBuf,
    /// Output prefix: writes PREFIX.csv and PREFIX.png (default: the spec's file stem).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceSpec {
    pub title: Option<String>,
    #[serde(default)]
    pub fixed: Fixed,
    pub cases: Vec<CurveSpec>,
    /// Whole periods discarded before the window.
    #[serde(default = "default_transient")]
    pub transient: u64,
    /// Periods shown.
    #[serde(default = "default_periods")]
    pub periods: u64,
    /// Samples per period (impacts, sticking and release are added exactly).
    #[serde(default = "default_samples")]
    pub samples: u64,
    /// Initial height above the box's mid-plane at t = 0 (σ) and lab velocity (√(gσ)).
    #[serde(default)]
    pub z0: f64,
    #[serde(default)]
    pub v0: f64,
    /// Panel columns of the figure.
    #[serde(default = "default_cols")]
    pub cols: usize,
}

fn default_transient() -> u64 {
    200
}
fn default_periods() -> u64 {
    3
}
fn default_samples() -> u64 {
    400
}
fn default_cols() -> usize {
    3
}

impl TraceSpec {
    pub fn check(&self) -> Result<()> {
        if self.cases.is_empty() {
            return Err(Error::invalid("cases", "at least one [[cases]] entry is needed"));
        }
        if self.transient > 10_000_000 {
            return Err(Error::range("transient", self.transient, "[0, 1e7]"));
        }
        if self.periods == 0 || self.periods > 1000 {
            return Err(Error::range("periods", self.periods, "[1, 1000]"));
        }
        if self.samples < 8 || self.samples > 100_000 {
            return Err(Error::range("samples", self.samples, "[8, 100000]"));
        }
        if self.periods * self.samples > 2_000_000 {
            return Err(Error::invalid("samples", "periods × samples must stay ≤ 2e6"));
        }
        if self.cols == 0 || self.cols > 10 {
            return Err(Error::range("cols", self.cols, "[1, 10]"));
        }
        check_range("v0", self.v0, -1e4, false, 1e4, false)?;
        let labels: Vec<&str> = self.cases.iter().map(|c| c.label.as_str()).collect();
        for (i, c) in self.cases.iter().enumerate() {
            let name = format!("cases[{i}] ({})", c.label);
            super::check_label("cases", "case", &labels, i)?;
            let s = overlay(&self.fixed, &c.fixed).setup().map_err(|e| Error::invalid(&name, e.to_string()))?;
            if !s.period().is_finite() {
                return Err(Error::invalid(
                    &format!("cases[{i}].fixed.profile"),
                    "a trace needs a periodic profile (sine or parabolic)",
                ));
            }
            let d = s.column().d;
            check_range("z0", self.z0, -d, false, d, false)
                .map_err(|e| Error::invalid(&name, format!("{e} (within (h − σ)/2 of the mid-plane)")))?;
        }
        Ok(())
    }
}

/// What a trace point is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Sample,
    Impact(Side),
    Stick(Side),
    Release(Side),
}

impl Kind {
    fn name(self) -> String {
        match self {
            Kind::Sample => "sample".into(),
            Kind::Impact(s) => format!("impact_{}", s.name()),
            Kind::Stick(s) => format!("stick_{}", s.name()),
            Kind::Release(s) => format!("release_{}", s.name()),
        }
    }
}

/// One point of a trace: t in periods from the window start, heights in σ above the mid-plane.
#[derive(Debug, Clone, Copy)]
pub struct Point {
    pub t: f64,
    pub z: f64,
    pub z_bottom: f64,
    pub z_top: f64,
    pub kind: Kind,
}

/// z(t) over `periods` periods after `transient` whole periods, `samples` per period.
/// Between events the flight is the exact parabola from the last post-event state; while the
/// grain rides a wall (after chattering collapsed) it sits on that wall's contact level.
pub fn trace<S: Solver>(s: &S, rn: f64, z0: f64, v0: f64, transient: u64, periods: u64, samples: u64) -> Vec<Point> {
    let period = s.period();
    let d = s.column().d;
    let g = s.column().g;
    let st0 = s.state_at(PhaseTime::ZERO, z0 + s.wall_offset(0.0), v0);
    let mut b = Bouncer::new(s.clone(), rn, st0);
    let start = PhaseTime { n: transient as i64, tau: 0.0 };
    let total = periods * samples;
    let sample_time = |j: u64| PhaseTime {
        n: transient as i64 + (j / samples) as i64,
        tau: (j % samples) as f64 * period / samples as f64,
    };
    let contact = |side: Side, tau: f64| -side.normal() * d + s.wall_offset(tau);
    let point = |t: PhaseTime, z: f64, kind: Kind| Point {
        t: t.since(&start, period) / period,
        z,
        z_bottom: -d + s.wall_offset(t.tau),
        z_top: d + s.wall_offset(t.tau),
        kind,
    };
    let mut seg: VState = st0;
    let mut on_wall: Option<Side> = None;
    let mut out = Vec::with_capacity(total as usize + 64);
    let mut j = 0u64;
    while j <= total {
        let ev = b.next();
        let ev_t = match ev {
            Some(Event::Impact { t, .. })
            | Some(Event::Stick { t, .. })
            | Some(Event::Release { t, .. })
            | Some(Event::StuckForever { t, .. }) => Some(t),
            Some(Event::Idle { .. }) | None => None,
        };
        // samples before this event belong to the current segment
        while j <= total {
            let tj = sample_time(j);
            if ev_t.is_some_and(|te| tj >= te) {
                break;
            }
            let z = match on_wall {
                Some(side) => contact(side, tj.tau),
                None => {
                    let (z, v) = s.lab(&seg);
                    let dt = tj.since(&seg.t, period);
                    z + v * dt - 0.5 * g * dt * dt
                }
            };
            out.push(point(tj, z, Kind::Sample));
            j += 1;
        }
        let Some(ev) = ev else { break };
        let in_window = |t: PhaseTime| t >= start && j <= total;
        match ev {
            Event::Impact { side, t, u_out, .. } => {
                on_wall = None;
                seg = if b.state.t == t {
                    b.state
                } else {
                    VState { t, piece: s.piece_of(t.tau), y: -side.normal() * d, u: u_out }
                };
                if in_window(t) {
                    out.push(point(t, contact(side, t.tau), Kind::Impact(side)));
                }
            }
            Event::Stick { side, t } | Event::StuckForever { side, t } => {
                on_wall = Some(side);
                if in_window(t) {
                    out.push(point(t, contact(side, t.tau), Kind::Stick(side)));
                }
            }
            Event::Release { side, t } => {
                on_wall = None;
                seg = b.state;
                if in_window(t) {
                    out.push(point(t, contact(side, t.tau), Kind::Release(side)));
                }
            }
            Event::Idle { .. } => {}
        }
    }
    out
}

pub fn run(a: &TraceArgs) -> Result<()> {
    let spec: TraceSpec = read_spec(&a.spec)?;
    spec.check()?;
    let (prefix, _lock) = prefix_of(&a.spec, a.out.as_deref())?;
    let mut csv = String::from("case,t,z,z_bottom,z_top,kind\n");
    let mut panels = Vec::new();
    let mut all_z = Vec::new();
    for c in &spec.cases {
        let setup = overlay(&spec.fixed, &c.fixed).setup()?;
        let (pts, regime) = with_solver!(&setup.solver(), s => {
            let pts = trace(s, setup.rn, spec.z0, spec.v0, spec.transient, spec.periods, spec.samples);
            let st = s.state_at(PhaseTime::ZERO, spec.z0 + s.wall_offset(0.0), spec.v0);
            let o = classify_from(s, setup.rn, st, &ClassifyParams::default());
            // in words, as the maps' legends
            let name = match (o.regime, o.period) {
                (shallowbox::map::classify::Regime::Periodic, Some(n)) => format!("period {n}T"),
                (r, _) => r.words().to_string(),
            };
            (pts, name)
        });
        for p in &pts {
            let _ = writeln!(csv, "{},{},{},{},{},{}", c.label, p.t, p.z, p.z_bottom, p.z_top, p.kind.name());
            all_z.extend([p.z, p.z_bottom, p.z_top]);
        }
        let line = |f: fn(&Point) -> f64| pts.iter().map(|p| (p.t, f(p))).collect::<Vec<_>>();
        panels.push(XyPanel {
            title: format!("{}: {}", c.label, regime),
            x: Axis::new("t (periods)", 0.0, spec.periods as f64),
            y: Axis::new("z (σ)", 0.0, 1.0),
            series: vec![
                Series {
                    label: "walls (centre contact level)".into(),
                    color: [60, 60, 60],
                    points: line(|p| p.z_bottom),
                    style: Style::Line,
                },
                Series { label: String::new(), color: [60, 60, 60], points: line(|p| p.z_top), style: Style::Line },
                Series {
                    // a case of its own colour is named; the others share the profile's entry
                    label: if c.color.is_some() {
                        format!("grain centre ({})", c.label)
                    } else {
                        format!("grain centre ({})", setup.profile.name())
                    },
                    // (by profile, so that the entries the legend lists apart are told apart)
                    color: c.color.unwrap_or(match setup.profile {
                        shallowbox::units::Profile::Sine => [210, 40, 40],
                        shallowbox::units::Profile::Parabolic => [30, 80, 220],
                        shallowbox::units::Profile::Sawtooth => [20, 140, 60],
                    }),
                    points: line(|p| p.z),
                    style: Style::Line,
                },
            ],
        });
    }
    let (lo, hi) = padded_range(all_z.into_iter());
    for p in &mut panels {
        p.y = Axis::new("z (σ)", lo, hi);
    }
    let csv_path = with_ext(&prefix, "csv");
    write_atomic(&csv_path, csv.as_bytes())?;
    let png_path = with_ext(&prefix, "png");
    let title = spec.title.clone().unwrap_or_else(|| "Grain height z(t)".to_string());
    xy_panels(&png_path, &title, &panels, spec.cols).inspect_err(|_| shallowbox::output::discard(&csv_path))?;
    say!("wrote {} and {}", csv_path.display(), png_path.display());
    Ok(())
}
