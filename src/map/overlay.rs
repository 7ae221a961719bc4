//! Exact regime boundaries over a map: each `[[curves]]` entry of a map spec names an orbit (by
//! the classifier's attractor at a start point) and a kind of curve. A one-parameter branch of
//! the orbit along the map's x axis (y held at the start's) locates the curve's crossings; each is
//! then followed in the (x, y) plane by two-parameter continuation, in every panel.
use super::continuation::{EventKind, Options, Problem};
use super::curves::{Curve, CurveKind, CurveOptions};
use super::cycle::{classified_cycle, Family, OrbitFilter};
use super::spec::{AxisSpec, Fixed};
use crate::error::{check_range, Error, Result};
use crate::with_solver;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One `[[curves]]` entry of a map spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    /// period_doubling, fold, branch_point, grazing or border (parabolic profile only).
    pub kind: String,
    /// Legend label.
    pub label: String,
    /// RGB line colour (default: black, orange, cyan by kind).
    #[serde(default, deserialize_with = "crate::spec_file::exact")]
    pub color: Option<[u8; 3]>,
    /// (x, y) where the classifier finds the orbit.
    #[serde(deserialize_with = "crate::spec_file::exact_required")]
    pub start: [f64; 2],
    /// Attractor filters at the start (as for `continue`).
    pub regime: Option<String>,
    pub period: Option<u32>,
    pub impacts: Option<u32>,
    pub top_hits: Option<u32>,
    /// Seeded initial conditions tried (default 16) and their seed (default 1).
    pub ics: Option<u64>,
    pub seed: Option<u64>,
    /// Points per direction of each curve (default 1000).
    pub max_points: Option<usize>,
}

impl BoundarySpec {
    /// The located event of the entry's kind.
    pub fn event(&self) -> Option<EventKind> {
        match self.kind.as_str() {
            "period_doubling" => Some(EventKind::PeriodDoubling),
            "fold" => Some(EventKind::Fold),
            "grazing" => Some(EventKind::Grazing),
            "border" => Some(EventKind::Border),
            "branch_point" => Some(EventKind::BranchPoint),
            _ => None,
        }
    }

    pub fn color(&self) -> [u8; 3] {
        self.color.unwrap_or(match self.event() {
            Some(EventKind::Fold) => [230, 140, 0],
            Some(EventKind::Grazing) => [0, 200, 220],
            Some(EventKind::Border) => [230, 0, 230],
            Some(EventKind::BranchPoint) => [0, 150, 70],
            _ => [0, 0, 0],
        })
    }

    /// Checks of the entry at its start in one panel (`fixed` the panel's parameters), before
    /// any work: the start is inside the model's domain, and a border is asked for only where
    /// the walls' motion has joints (the parabolic profile).
    pub fn check_in(&self, i: usize, fixed: &Fixed, x: &AxisSpec, y: &AxisSpec) -> Result<()> {
        let [x0, y0] = self.start;
        let fam = Family { fixed: fixed.with(y.param, y0), params: vec![x.param] };
        let setup = fam.setup(&[x0]).map_err(|e| {
            Error::invalid(&format!("curves[{i}].start"), format!("({x0}, {y0}) is outside the model's domain: {e}"))
        })?;
        if self.event() == Some(EventKind::Border) && setup.profile != crate::units::Profile::Parabolic {
            return Err(Error::invalid(
                &format!("curves[{i}].kind"),
                "border: only the parabolic profile's wall motion has joints to cross",
            ));
        }
        Ok(())
    }

    /// Checks before any work; `i` is the entry's index, axes the map's.
    pub fn check(&self, i: usize, x: &AxisSpec, y: &AxisSpec) -> Result<()> {
        let key = |k: &str| format!("curves[{i}].{k}");
        if self.event().is_none() {
            return Err(Error::invalid(
                &key("kind"),
                format!("\"{}\": allowed period_doubling, fold, branch_point, grazing or border", self.kind),
            ));
        }
        if self.label.is_empty() || self.label.contains([',', '\n', '"']) {
            return Err(Error::invalid(&key("label"), "must be non-empty, without commas, quotes or newlines"));
        }
        check_range(&key("start[0]"), self.start[0], x.min, false, x.max, false)?;
        check_range(&key("start[1]"), self.start[1], y.min, false, y.max, false)?;
        if let Some(r) = &self.regime {
            if !["bottom_T", "both_T", "both_2T", "periodic"].contains(&r.as_str()) {
                return Err(Error::invalid(
                    &key("regime"),
                    format!("\"{r}\" is not a periodic regime: bottom_T, both_T, both_2T or periodic"),
                ));
            }
        }
        if let Some(n) = self.ics.filter(|n| *n == 0 || *n > 10_000) {
            return Err(Error::range(&key("ics"), n, "[1, 10000]"));
        }
        OrbitFilter::check_counts(self.period, self.impacts, self.top_hits, key)?;
        if let Some(n) = self.max_points.filter(|n| *n < 2 || *n > 1_000_000) {
            return Err(Error::range(&key("max_points"), n, "[2, 1000000]"));
        }
        Ok(())
    }
}

/// The computed curves of one entry in one panel: polylines in (x, y).
#[derive(Debug, Clone, PartialEq)]
pub struct Boundary {
    pub entry: usize,
    pub panel: usize,
    pub segments: Vec<Vec<(f64, f64)>>,
    /// Why nothing was drawn, if so (no such orbit at the start, no crossing on the branch).
    pub note: Option<String>,
}

/// Every entry in every panel (`panels[k]` the panel's fixed parameters), in parallel.
pub fn boundaries(entries: &[BoundarySpec], panels: &[Fixed], x: &AxisSpec, y: &AxisSpec) -> Vec<Boundary> {
    let jobs: Vec<(usize, usize)> = (0..entries.len()).flat_map(|e| (0..panels.len()).map(move |p| (e, p))).collect();
    jobs.into_par_iter().map(|(e, p)| boundary(&entries[e], e, p, &panels[p], x, y)).collect()
}

fn boundary(b: &BoundarySpec, entry: usize, panel: usize, fixed: &Fixed, x: &AxisSpec, y: &AxisSpec) -> Boundary {
    let none = |why: String| Boundary { entry, panel, segments: vec![], note: Some(why) };
    let want = b.event().unwrap_or(EventKind::PeriodDoubling);
    let [x0, y0] = b.start;
    let fam1 = Family { fixed: fixed.with(y.param, y0), params: vec![x.param] };
    let Ok(setup) = fam1.setup(&[x0]) else { return none("the start is outside the model's domain".into()) };
    let f = OrbitFilter { regime: b.regime.clone(), period: b.period, impacts: b.impacts, top_hits: b.top_hits };
    let found =
        with_solver!(&setup.solver(), s => classified_cycle(s, setup.rn, b.ics.unwrap_or(16), b.seed.unwrap_or(1), &f));
    let Some((cycle, xs)) = found else { return none("no matching periodic orbit at the start".into()) };
    let Ok(prob) = Problem::new(fam1, cycle.clone(), x0) else { return none("no setup at the start".into()) };
    let Ok(z0) = prob.converge_at(xs, x0) else { return none("Newton's method failed at the start".into()) };
    let opts = Options {
        range: [x.min, x.max],
        switch_depth: 0,
        watch_gaps: want == EventKind::Grazing,
        ..Default::default()
    };
    let Ok(pts) = prob.branch(z0, &opts) else { return none("the branch could not be started".into()) };
    let fam2 = Family { fixed: fixed.clone(), params: vec![x.param, y.param] };
    let co = CurveOptions {
        range: [[x.min, x.max], [y.min, y.max]],
        max_points: b.max_points.unwrap_or(1000),
        ..Default::default()
    };
    // branch points, like grazing and borders, are located row by row: at a branch point the
    // fold's equations (a multiplier +1) are singular, since the branch itself passes on
    let kind = match want {
        EventKind::Fold => CurveKind::Fold,
        EventKind::PeriodDoubling => CurveKind::PeriodDoubling,
        _ => {
            let segments = event_rows(&cycle, xs, fixed, b.start, x, y, want, BORDER_ROWS);
            let note = segments.is_empty().then(|| format!("no {} crossing on the rows", b.kind));
            return Boundary { entry, panel, segments, note };
        }
    };
    let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
    for p in pts.iter().filter(|p| p.event == Some(want)) {
        // a crossing already on a computed curve is not followed again
        let crosses = |seg: &Vec<(f64, f64)>| {
            seg.windows(2).any(|w| {
                let (a, b) = (w[0], w[1]);
                if (a.1 - y0) * (b.1 - y0) > 0.0 || a.1 == b.1 {
                    return false;
                }
                let xc = a.0 + (b.0 - a.0) * (y0 - a.1) / (b.1 - a.1);
                (xc - p.lam).abs() < 1e-3 * (x.max - x.min)
            })
        };
        if segments.iter().any(crosses) {
            continue;
        }
        let Ok(c) = Curve::new(fam2.clone(), cycle.clone(), kind, [p.lam, y0]) else { continue };
        let Ok(z) = c.start(p.x, [p.lam, y0]) else { continue };
        if let Ok(cp) = c.curve(z, &co) {
            segments.push(cp.iter().map(|q| (q.lam[0], q.lam[1])).collect());
        }
    }
    let note = segments.is_empty().then(|| format!("no {} crossing on the branch", b.kind));
    Boundary { entry, panel, segments, note }
}

/// Rows of the map on which grazing and border curves are located.
const BORDER_ROWS: usize = 200;

/// Grazing or border curves (`event`) row by row: such a curve is where the orbit stops existing
/// with its wall sequence (or turns back at a joint), the edge of its domain, where a
/// two-parameter corrector's iterates step outside and fail. Instead the orbit (`cycle` from start
/// `xs` at `start`) is followed along y at x = start[0], and on each of `rows` rows a branch along
/// x locates the crossings (each to 1e-10 in x), joined row to row.
#[allow(clippy::too_many_arguments)]
pub fn event_rows(
    cycle: &super::cycle::Cycle,
    xs: [f64; 2],
    fixed: &Fixed,
    start: [f64; 2],
    x: &AxisSpec,
    y: &AxisSpec,
    event: EventKind,
    rows: usize,
) -> Vec<Vec<(f64, f64)>> {
    let [x0, y0] = start;
    let famy = Family { fixed: fixed.with(x.param, x0), params: vec![y.param] };
    let Ok(py) = Problem::new(famy, cycle.clone(), y0) else { return vec![] };
    let Ok(zy) = py.converge_at(xs, y0) else { return vec![] };
    let oy =
        Options { range: [y.min, y.max], switch_depth: 0, watch_gaps: false, max_step: 0.01, ..Default::default() };
    let Ok(along_y) = py.branch(zy, &oy) else { return vec![] };
    let n_rows = rows;
    let row_y = |r: usize| y.min + (r as f64 + 0.5) * (y.max - y.min) / n_rows as f64;
    let rows: Vec<Vec<f64>> = (0..n_rows)
        .into_par_iter()
        .map(|r| {
            let yr = row_y(r);
            let Some(near) = along_y.iter().min_by(|a, b| (a.lam - yr).abs().total_cmp(&(b.lam - yr).abs())) else {
                return vec![];
            };
            let fam = Family { fixed: fixed.with(y.param, yr), params: vec![x.param] };
            let Ok(p) = Problem::new(fam, cycle.clone(), x0) else { return vec![] };
            let Ok(z) = p.converge_at(near.x, x0) else { return vec![] };
            let watch_gaps = event == EventKind::Grazing;
            let o = Options { range: [x.min, x.max], switch_depth: 0, watch_gaps, ..Default::default() };
            let Ok(pts) = p.branch(z, &o) else { return vec![] };
            let mut xs: Vec<f64> = pts.iter().filter(|q| q.event == Some(event)).map(|q| q.lam).collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * (x.max - x.min));
            xs
        })
        .collect();
    // each crossing continues the segment that ended on the row below nearest to it (within 2%
    // of the x range), else starts one
    let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        let yr = row_y(r);
        let mut next = Vec::new();
        for &xv in row {
            let near = open
                .iter()
                .copied()
                .filter(|&k| !next.contains(&k))
                .map(|k| (k, (segments[k].last().unwrap().0 - xv).abs()))
                .filter(|&(_, d)| d < 0.02 * (x.max - x.min))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let k = match near {
                Some((k, _)) => k,
                None => {
                    segments.push(Vec::new());
                    segments.len() - 1
                }
            };
            segments[k].push((xv, yr));
            next.push(k);
        }
        open = next;
    }
    segments.retain(|s| !s.is_empty());
    segments
}
