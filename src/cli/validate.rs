//! `shallowbox validate SPEC.toml`: relative difference of the steady bounce velocities of each
//! curve against the first (the reference) along the swept axis, and the first axis value where
//! it exceeds each threshold. Same spec format as `bifurcation` (plus `thresholds`).
//!
//! At every axis value both curves are classified from the same seeded initial conditions; the
//! attractors are matched by regime, period, impacts per cycle and number of velocities per wall
//! (both_T preferred, then any periodic pair), and among matching pairs the closest is taken
//! (nearest-neighbour identification of "the same attractor").
use super::bifurcation::{prefix_of, tidy, BifSpec, BifurcationArgs};
use rayon::prelude::*;
use shallowbox::error::{Error, Result};
use shallowbox::map::classify::{classify_point, Attractor, ClassifyParams, Regime};
use shallowbox::output::with_ext;
use shallowbox::output::write_atomic;
use shallowbox::render::{xy_panels, Axis, Series, Style, XyPanel};
use shallowbox::seed::mix;
use shallowbox::spec_file::read_spec;
use shallowbox::with_solver;
use std::fmt::Write as _;

pub type ValidateArgs = BifurcationArgs;

/// The matched pair at one axis value.
#[derive(Debug, Clone)]
pub struct Match {
    pub regime: Regime,
    pub period: u32,
    pub hits: u32,
    pub reference: Attractor,
    pub compared: Attractor,
    /// max over walls and velocities of |v_cmp − v_ref| / |v_ref|.
    pub rel_diff: f64,
}

fn rel_diff(a: &Attractor, b: &Attractor) -> Option<f64> {
    if a.period.is_none()
        || a.regime != b.regime
        || a.period != b.period
        || a.impacts_per_cycle != b.impacts_per_cycle
        || a.top_v_out.len() != b.top_v_out.len()
        || a.bottom_v_out.len() != b.bottom_v_out.len()
    {
        return None;
    }
    let pairs = a.top_v_out.iter().zip(&b.top_v_out).chain(a.bottom_v_out.iter().zip(&b.bottom_v_out));
    Some(pairs.map(|(r, c)| (c - r).abs() / r.abs()).fold(0.0, f64::max))
}

/// The closest matching pair, both_T first.
pub fn match_attractors(r: &[Attractor], c: &[Attractor]) -> Option<Match> {
    let mut best: Option<Match> = None;
    for a in r {
        for b in c {
            let Some(d) = rel_diff(a, b) else { continue };
            let better = match &best {
                None => true,
                Some(m) => {
                    let (pa, pm) = (a.regime == Regime::BothT, m.regime == Regime::BothT);
                    (pa && !pm) || (pa == pm && d < m.rel_diff)
                }
            };
            if better {
                best = Some(Match {
                    regime: a.regime,
                    period: a.period.unwrap_or(0),
                    hits: a.impacts_per_cycle.unwrap_or(0),
                    reference: a.clone(),
                    compared: b.clone(),
                    rel_diff: d,
                });
            }
        }
    }
    best
}

fn summary(att: &[Attractor]) -> String {
    att.iter().map(|a| format!("{}:{:.3}", a.regime.name(), a.basin_fraction)).collect::<Vec<_>>().join(";")
}

fn list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(";")
}

/// Whether a velocity `v` after `prev` at the next axis point belongs to another mode (a jump of
/// more than a quarter of it): the lines of one orbit are broken there.
fn other_mode(prev: f64, v: f64) -> bool {
    (prev - v).abs() > 0.25 * v.abs()
}

pub fn run(a: &ValidateArgs) -> Result<()> {
    let spec: BifSpec = read_spec(&a.spec)?;
    spec.check()?;
    if spec.curves.len() < 2 {
        return Err(Error::invalid("curves", "validate needs a reference curve and at least one to compare"));
    }
    let thresholds = spec.thresholds.clone().unwrap_or_else(|| vec![0.01, 0.05]);
    if thresholds.is_empty() || thresholds.len() > 100 {
        return Err(Error::range("thresholds", format!("{} values", thresholds.len()), "1 to 100 values"));
    }
    for (i, &t) in thresholds.iter().enumerate() {
        // relative differences: above 10 (1000%) two curves no longer describe the same quantity;
        // below 1e-6 a difference is round-off of the classifier's orbits (their tolerance)
        shallowbox::error::check_range(&format!("thresholds[{i}]"), t, 1e-6, false, 10.0, false)?;
        // increasing, each once: the report's "largest difference before the first crossing"
        // is that of the smallest threshold
        if i > 0 && !(t > thresholds[i - 1]) {
            return Err(Error::invalid(
                &format!("thresholds[{i}]"),
                format!(
                    "{t} must be greater than thresholds[{}] = {} (increasing, each once)",
                    i - 1,
                    thresholds[i - 1]
                ),
            ));
        }
    }
    let (prefix, _lock) = prefix_of(&a.spec, a.out.as_deref())?;
    let t0 = std::time::Instant::now();
    let (nc, nx) = (spec.curves.len(), spec.axis.n);
    let p = ClassifyParams::default();
    let pool = super::thread_pool(a.threads)?;
    let cells: Vec<Result<Vec<Attractor>>> = pool.install(|| {
        (0..nc * nx)
            .into_par_iter()
            .map(|q| {
                let (i, j) = (q / nx, q % nx);
                let setup = spec.setup(i, j)?;
                let stream = mix(spec.seed, j as u64);
                Ok(with_solver!(&setup.solver(), s => classify_point(s, setup.rn, spec.ics, stream, &p)))
            })
            .collect()
    });
    let cells: Vec<Vec<Attractor>> = cells.into_iter().collect::<Result<_>>()?;

    let key = spec.axis.param.key();
    let mut csv = format!(
        "curve,{key},regime,period,impacts_per_cycle,ref_top,cmp_top,ref_bottom,cmp_bottom,rel_diff,ref_attractors,cmp_attractors\n"
    );
    let rf = &spec.curves[0];
    let mut report = String::new();
    let _ = writeln!(
        report,
        "reference: {}; {} values of {} in [{}, {}]; {} initial conditions each (seed {})",
        rf.label, nx, key, spec.axis.min, spec.axis.max, spec.ics, spec.seed
    );
    let mut panels_v: Vec<Series> = Vec::new();
    let mut panels_d: Vec<Series> = Vec::new();
    // reference drawn as lines (one per wall, broken where unmatched or multi-valued) over the
    // compared points, so both stay visible where they coincide
    let mut ref_lines: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
    let mut ref_pts = Vec::new();
    for i in 1..nc {
        let c = &spec.curves[i];
        let mut first: Vec<Option<f64>> = vec![None; thresholds.len()];
        let mut unmatched: Vec<(f64, f64)> = Vec::new(); // runs of axis values with no match
        let mut prev_unmatched = false;
        let mut max_below: Option<(f64, f64)> = None; // largest diff before the first threshold
        let mut d_pts = Vec::new();
        let mut v_pts = Vec::new();
        // the reference orbit matched at the previous point: a jump to another orbit (or a gap
        // with no match) breaks the difference's line, which compares one orbit along a branch
        let mut prev_ref: Option<Vec<f64>> = None;
        for j in 0..nx {
            let x = tidy(spec.axis.value(j));
            let (r, cm) = (&cells[j], &cells[i * nx + j]);
            let m = match_attractors(r, cm);
            let was_unmatched = std::mem::replace(&mut prev_unmatched, m.is_none());
            match &m {
                Some(m) => {
                    let _ = writeln!(
                        csv,
                        "{},{x},{},{},{},{},{},{},{},{},{},{}",
                        c.label,
                        m.regime.name(),
                        m.period,
                        m.hits,
                        list(&m.reference.top_v_out),
                        list(&m.compared.top_v_out),
                        list(&m.reference.bottom_v_out),
                        list(&m.compared.bottom_v_out),
                        m.rel_diff,
                        summary(r),
                        summary(cm)
                    );
                    for (k, &t) in thresholds.iter().enumerate() {
                        if first[k].is_none() && m.rel_diff > t {
                            first[k] = Some(x);
                        }
                    }
                    if first[0].is_none() && max_below.is_none_or(|(_, d)| m.rel_diff > d) {
                        max_below = Some((x, m.rel_diff));
                    }
                    let cur: Vec<f64> =
                        m.reference.top_v_out.iter().chain(&m.reference.bottom_v_out).copied().collect();
                    let same_orbit = prev_ref
                        .as_ref()
                        .is_some_and(|p| p.len() == cur.len() && p.iter().zip(&cur).all(|(&a, &b)| !other_mode(a, b)));
                    if !same_orbit && !d_pts.is_empty() {
                        d_pts.push((x, f64::NAN));
                    }
                    prev_ref = Some(cur);
                    d_pts.push((x, m.rel_diff.max(1e-12).log10()));
                    for &v in m.compared.top_v_out.iter().chain(&m.compared.bottom_v_out) {
                        v_pts.push((x, v));
                    }
                    if i == 1 {
                        for (w, vs) in [&m.reference.top_v_out, &m.reference.bottom_v_out].into_iter().enumerate() {
                            let line = &mut ref_lines[w];
                            if let [v] = vs[..] {
                                // a jump to another mode breaks the line
                                if line.last().is_some_and(|p: &(f64, f64)| other_mode(p.1, v)) {
                                    line.push((x, f64::NAN));
                                }
                                line.push((x, v));
                            } else {
                                line.push((x, f64::NAN));
                                ref_pts.extend(vs.iter().map(|&v| (x, v)));
                            }
                        }
                    }
                }
                None => {
                    prev_ref = None;
                    let _ = writeln!(csv, "{},{x},none,,,,,,,,{},{}", c.label, summary(r), summary(cm));
                    if i == 1 {
                        ref_lines.iter_mut().for_each(|l| l.push((x, f64::NAN)));
                    }
                    match unmatched.last_mut() {
                        Some(r) if was_unmatched => r.1 = x,
                        _ => unmatched.push((x, x)),
                    }
                }
            }
        }
        let _ = writeln!(report, "{} against {}:", c.label, rf.label);
        for (k, &t) in thresholds.iter().enumerate() {
            match first[k] {
                Some(x) => {
                    let _ = writeln!(report, "  first {key} with relative difference > {}%: {x}", percent(t));
                }
                None => {
                    let _ = writeln!(report, "  relative difference stays ≤ {}% over the matched points", percent(t));
                }
            }
        }
        if let Some((x, d)) = max_below {
            let _ =
                writeln!(report, "  largest difference before the first crossing: {:.3}% at {key} = {x}", 100.0 * d);
        }
        if unmatched.is_empty() {
            let _ = writeln!(report, "  a matching periodic attractor exists at every {key}");
        } else {
            let runs: Vec<String> =
                unmatched.iter().map(|(a, b)| if a == b { format!("{a}") } else { format!("{a}–{b}") }).collect();
            let _ = writeln!(
                report,
                "  no matching periodic attractor (chaos, or different modes) at {key} = {}",
                runs.join(", ")
            );
        }
        let color = c.color_at(i);
        panels_v.push(Series { label: c.label.clone(), color, points: v_pts, style: Style::Points });
        panels_d.push(Series { label: c.label.clone(), color, points: d_pts, style: Style::LineWithPoints });
    }
    let rc = rf.color_at(0);
    let [top_line, bottom_line] = ref_lines;
    panels_v.push(Series { label: rf.label.clone(), color: rc, points: top_line, style: Style::Line });
    panels_v.push(Series { label: String::new(), color: rc, points: bottom_line, style: Style::Line });
    if !ref_pts.is_empty() {
        panels_v.push(Series { label: rf.label.clone(), color: rc, points: ref_pts, style: Style::Points });
    }
    let csv_path = with_ext(&prefix, "csv");
    write_atomic(&csv_path, csv.as_bytes())?;
    let txt_path = with_ext(&prefix, "txt");
    write_atomic(&txt_path, report.as_bytes()).inspect_err(|_| shallowbox::output::discard(&csv_path))?;

    let x_axis = Axis::new(spec.axis.param.label(), spec.axis.min, spec.axis.max);
    let vy = super::bifurcation::padded_range(panels_v.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let (dmin, dmax) = super::bifurcation::padded_range(panels_d.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let grays = [[120, 120, 120], [230, 140, 0], [140, 60, 170], [0, 160, 170]];
    for (k, &t) in thresholds.iter().enumerate() {
        panels_d.push(Series {
            label: format!("{}% threshold", percent(t)),
            color: grays[k % grays.len()],
            points: vec![(spec.axis.min, t.log10()), (spec.axis.max, t.log10())],
            style: Style::Line,
        });
    }
    let lo = dmin.min(thresholds.iter().fold(f64::INFINITY, |a, t| a.min(t.log10())) - 0.2);
    let hi = dmax.max(thresholds.iter().fold(f64::NEG_INFINITY, |a, t| a.max(t.log10())) + 0.2);
    let panels = [
        XyPanel {
            title: "matched steady velocities (top < 0 < bottom)".into(),
            x: x_axis.clone(),
            y: Axis::new("v after impact (√(gσ))", vy.0, vy.1),
            series: panels_v,
        },
        XyPanel {
            title: "relative difference".into(),
            x: x_axis,
            y: Axis::new("log10 of max |Δv|/|v|", lo, hi),
            series: panels_d,
        },
    ];
    let title = spec.title.clone().unwrap_or_else(|| "Validation against the reference curve".into());
    let png_path = with_ext(&prefix, "png");
    xy_panels(&png_path, &title, &panels, 2).inspect_err(|_| {
        shallowbox::output::discard(&csv_path);
        shallowbox::output::discard(&txt_path);
    })?;
    shallowbox::output::print(&report)?;
    say!(
        "wrote {}, {} and {} ({:.1} s)",
        csv_path.display(),
        txt_path.display(),
        png_path.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// A relative threshold as a percentage, as written (1e-6 is 0.0001%, not the 0.00009999999999999999
/// that 100 × 1e-6 rounds to): ten significant digits.
fn percent(t: f64) -> String {
    let p: f64 = format!("{:.9e}", 100.0 * t).parse().unwrap_or(100.0 * t);
    format!("{p}")
}

#[cfg(test)]
mod tests {
    #[test]
    fn thresholds_read_as_written() {
        // 100 × 1e-6 and 100 × 0.07 round to 0.00009999999999999999 and 7.000000000000001
        for (t, p) in [(1e-6, "0.0001"), (0.07, "7"), (0.01, "1"), (10.0, "1000"), (0.125, "12.5")] {
            assert_eq!(super::percent(t), p);
        }
    }
}
