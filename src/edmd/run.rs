//! Running a scene: samples (CSV), snapshots (PNG), extended-XYZ frames, atomic checkpoints
//! and exact resume. All outputs are functions of the state at sample instants, which sampling
//! never changes, so a resumed run writes the same files as an unbroken one.
use super::checkpoint::{self, Dec, Enc};
use super::observe::{n_strips, STRIP_WIDTH_NAMES};
use super::sample::{sample_loop, End, Measured, Sampling};
use super::scene::Scene;
use super::state::Mode;
use super::system::System;
use crate::error::{Error, Result};
use crate::impact::Solver;
use crate::output::{push_num, write_atomic};
use crate::render;
use crate::with_solver;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOpts {
    pub out: PathBuf,
    pub resume: bool,
    pub progress: bool,
    /// stop (as if killed) after this many samples of this invocation (tests)
    pub stop_after: Option<u64>,
}

/// One CSV row.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Row {
    pub k: u64,
    pub t: f64,
    pub events: u64,
    pub pair: u64,
    pub wall: u64,
    pub e_h: f64,
    pub e_v: f64,
    pub e_rot: f64,
    pub riding: u64,
    pub n_max: f64,
    pub n_min: f64,
    pub contrast: f64,
    /// contrast for each of `observe::STRIP_WIDTHS`
    pub c_widths: [f64; 4],
    /// `observe::mode1_sq`: the squared first Fourier amplitude of the density along x
    pub a1_sq: f64,
}

const ROW_F64: usize = 17;

impl Row {
    fn to_f64(self) -> [f64; ROW_F64] {
        [
            self.k as f64,
            self.t,
            self.events as f64,
            self.pair as f64,
            self.wall as f64,
            self.e_h,
            self.e_v,
            self.e_rot,
            self.riding as f64,
            self.n_max,
            self.n_min,
            self.contrast,
            self.c_widths[0],
            self.c_widths[1],
            self.c_widths[2],
            self.c_widths[3],
            self.a1_sq,
        ]
    }
    fn from_f64(a: &[f64]) -> Row {
        Row {
            k: a[0] as u64,
            t: a[1],
            events: a[2] as u64,
            pair: a[3] as u64,
            wall: a[4] as u64,
            e_h: a[5],
            e_v: a[6],
            e_rot: a[7],
            riding: a[8] as u64,
            n_max: a[9],
            n_min: a[10],
            contrast: a[11],
            c_widths: [a[12], a[13], a[14], a[15]],
            a1_sq: a[16],
        }
    }
}

pub const CSV_HEADER: &str =
    "sample,t_periods,events,pair_collisions,wall_impacts,e_horizontal,e_vertical,e_rotational,riding,n_max,n_min,contrast,\
     c_w1,c_w2,c_w4.65,c_w9,a1_sq";

/// What a run reports at its end.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub samples: u64,
    pub events: u64,
    pub seconds: f64,
    pub events_per_second: f64,
    pub mean_contrast: f64,
    pub averaged_samples: u64,
    pub finished: bool,
    /// The run was finished already (its checkpoint at the last sample, its summary.json
    /// written) and was left as it is.
    pub untouched: bool,
}

/// One frame of the animated top view: sample time, contrast, (x, y, below mid-height).
struct AnimFrame {
    t: f64,
    c: f64,
    discs: Vec<(f64, f64, bool)>,
}

/// Run state carried across checkpoints besides the system.
struct Acc {
    frames: Vec<AnimFrame>,
    next: u64,
    rows: Vec<Row>,
    profile_sum: Vec<f64>,
    n_avg: u64,
    contrast_sum: f64,
}

/// The files of fixed name a run writes into its directory, the checkpoint first and then the
/// summary (the order `--fresh` removes them in: a kill in between leaves a finished run whole);
/// beside them the top views `top_NNNNNN.png` and, in `xyz/`, the frames `frame_NNNNNN.xyz`.
pub const RUN_FILES: [&str; 6] =
    ["checkpoint.bin", "summary.json", "timeseries.csv", "profile.csv", "contrast.png", "animation.png"];

/// Run the scene in `path`, writing into `opts.out`.
pub fn run_scene(path: &Path, opts: &RunOpts) -> Result<Summary> {
    run_scene_text(path, &crate::output::read_spec_text(path)?, opts)
}

/// Run the scene `text` read from `path` (read once: a pipe can be read only once), writing
/// into `opts.out`; `path` names it in errors and places a relative start frame.
pub fn run_scene_text(path: &Path, text: &str, opts: &RunOpts) -> Result<Summary> {
    let mut sc = Scene::from_toml(text, &path.display().to_string())?;
    // a start frame is named relative to the scene file
    if let (Some(f), Some(dir)) = (&sc.grains.from, path.parent()) {
        if std::path::Path::new(f).is_relative() {
            sc.grains.from = Some(dir.join(f).display().to_string());
        }
    }
    // a resumed run's state is its checkpoint's: no start frame is read, no placement drawn
    let resuming = opts.resume && opts.out.join("checkpoint.bin").exists();
    let st = super::start_from(&sc, !resuming)?;
    let name = sc
        .title
        .clone()
        .unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "scene".into()));
    with_solver!(st.solver, s => {
        let sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        drive(sys, &sc, text, &name, opts)
    })
}

fn drive<S: Solver>(mut sys: System<S>, sc: &Scene, text: &str, name: &str, opts: &RunOpts) -> Result<Summary> {
    let out = &opts.out;
    crate::output::make_dir(out)?;
    // before the first event, so that a name taken (a directory where a table goes, a file
    // named xyz) cannot stop the run at its first sample or at its end: the fixed outputs and
    // their partial files, and the frames' directory (the last sample always writes a frame)
    for f in RUN_FILES {
        let p = out.join(f);
        crate::output::check_target("--out", &p)?;
        crate::output::check_target("--out", &crate::output::partial_path(&p))?;
    }
    let xyz_dir = out.join("xyz");
    crate::output::make_dir(&xyz_dir)?;
    let r = &sc.run;
    let period = sys.period();
    let spp = r.samples_per_period as u64;
    let total = (r.periods * spp as f64).round() as u64;
    let ns = n_strips(sc.bx.lx, r.strip_width);
    let ckpt = out.join("checkpoint.bin");
    let mut acc =
        Acc { frames: vec![], next: 0, rows: vec![], profile_sum: vec![0.0; ns], n_avg: 0, contrast_sum: 0.0 };
    if opts.resume && ckpt.exists() {
        let bytes = crate::output::read_regular_bytes(&ckpt)?;
        let name = ckpt.display().to_string();
        let mut d = Dec::new(checkpoint::unseal(&bytes, &name)?, &name);
        let mut old_periods = r.periods;
        checkpoint::decode(&mut sys, &mut d, |old| {
            if old == text {
                return Ok(());
            }
            old_periods = check_extension(old, text, &ckpt)?;
            Ok(())
        })?;
        acc = decode_acc(&mut d, ns)?;
        d.finish()?;
        let old_total = (old_periods * spp as f64).round() as u64;
        if acc.next == old_total + 1 && old_total < total {
            // a finished run extended: its last sample took an animation frame whatever the
            // interval, which the longer run does not
            unforce_last(&mut acc, r, old_total);
        }
        if acc.next == total + 1 && out.join("summary.json").exists() {
            // finished, and its summary (which holds the run's own timings) written
            let mut s = summary(&sys, &acc, sys.counts.events, Instant::now(), true);
            s.untouched = true;
            return Ok(s);
        }
        if acc.next > total + 1 {
            return Err(Error::invalid(
                "run.periods",
                format!(
                    "{}: the run in {} is already at sample {} (t = {} T): it can be extended, not shortened",
                    r.periods,
                    out.display(),
                    acc.next - 1,
                    acc.rows.last().map_or(0.0, |q| q.t)
                ),
            ));
        }
    }
    // summary.json marks a finished run: a run that goes on (an extension, a fresh start) has
    // none until it finishes, so that a kill never leaves one beside a longer, unfinished run
    crate::output::discard(&out.join("summary.json"));
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_position(acc.next.min(total));
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let clock = Instant::now();
    let ev0 = sys.counts.events;
    let mut done_here = 0u64;
    let how = Sampling { spp, lx: sc.bx.lx, ly: sc.bx.ly, ns, max_events: None };
    let end = sample_loop(&mut sys, acc.next, total, &how, |sys, smp| -> Result<bool> {
        let Measured { k, t, snap, profile: prof, c, c_widths, a1_sq, e } = smp;
        let tp = t.periods(period);
        let cn = &sys.counts;
        let row = Row {
            k,
            t: tp,
            events: cn.events,
            pair: cn.pair,
            wall: cn.wall_bottom + cn.wall_top,
            e_h: e.horizontal,
            e_v: e.vertical,
            e_rot: e.rotational,
            riding: (sys.grains.iter().filter(|g| matches!(g.mode, Mode::Ride(_))).count()
                + sys.leans.iter().flatten().count()) as u64,
            n_max: prof.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            n_min: prof.iter().cloned().fold(f64::INFINITY, f64::min),
            contrast: c,
            c_widths,
            a1_sq,
        };
        acc.rows.push(row);
        if tp >= r.warmup {
            for (a, b) in acc.profile_sum.iter_mut().zip(&prof) {
                *a += b;
            }
            acc.n_avg += 1;
            acc.contrast_sum += c;
        }
        let last = k == total;
        let every = |m: u32| (m > 0 && k.is_multiple_of(m as u64)) || last;
        let off = sys.wall_offset(t);
        let discs = || -> Vec<(f64, f64, bool)> { snap.iter().map(|s| (s.0[0], s.0[1], s.0[2] < off)).collect() };
        if every(r.snapshot_every) {
            let title = format!("{name}: N = {}, t = {tp:.2} T, c = {c:.3}", sys.n());
            render::top_view(&out.join(format!("top_{k:06}.png")), &title, sc.bx.lx, sc.bx.ly, &discs())?;
        }
        if r.animation_every > 0 && every(r.animation_every) {
            acc.frames.push(AnimFrame { t: tp, c, discs: discs() });
        }
        if every(r.xyz_every) {
            // the last sample writes a frame even with xyz_every = 0
            crate::output::make_dir(&xyz_dir)?;
            let amp = with_amp(sc);
            let hz = sc.bx.height + 2.0 * amp;
            let order = sys.by_label();
            write_xyz_file(&xyz_dir.join(format!("frame_{k:06}.xyz")), &snap, &order, sc.bx.lx, sc.bx.ly, hz, tp)?;
        }
        acc.next += 1;
        done_here += 1;
        let secs = clock.elapsed().as_secs_f64().max(1e-9);
        let rate = (sys.counts.events - ev0) as f64 / secs;
        let mean =
            if acc.n_avg > 0 { format!("{:.3}", acc.contrast_sum / acc.n_avg as f64) } else { "(warm-up)".into() };
        bar.set_position(k.min(total));
        bar.set_message(format!("{tp:.1}/{} T  {:.2} M events/s  c = {c:.3}  <c> = {mean}", r.periods, rate / 1e6));
        let stop = opts.stop_after.is_some_and(|m| done_here >= m);
        let regular = r.checkpoint_every > 0 && k.is_multiple_of(r.checkpoint_every as u64);
        if regular {
            // relabel in spatial order at the regular checkpoint instants, in unbroken and
            // resumed runs alike (an early stop writes the state without relabelling)
            sys.reorder();
        }
        if regular || last || stop {
            save(out, &ckpt, sys, text, &acc, ns, sc)?;
        }
        Ok(last || !stop)
    })?;
    match end {
        End::Stalled(st) => {
            save(out, &ckpt, &sys, text, &acc, ns, sc)?;
            bar.abandon();
            return Err(Error::Stopped(format!("{name}: {} (state saved in {})", st.describe(period), ckpt.display())));
        }
        End::Stopped => {
            bar.abandon();
            return Ok(summary(&sys, &acc, ev0, clock, false));
        }
        End::Done | End::Budget => {}
    }
    bar.finish();
    write_contrast_plot(out, &acc, name, sc)?;
    if !acc.frames.is_empty() {
        write_animation(out, &acc, name, sc, period.is_finite())?;
    }
    let s = summary(&sys, &acc, ev0, clock, true);
    write_summary(out, &sys, &s, sc, &acc)?;
    Ok(s)
}

/// Drop the animation frame that sample `k`, the last of a finished run, took only for being the
/// last, so that the run extended past it animates and checkpoints as the run started with the
/// longer time. Its top view and frame (written beyond their intervals too) stay: they were
/// reported.
fn unforce_last(acc: &mut Acc, r: &super::scene::RunSpec, k: u64) {
    if r.animation_every > 0 && !k.is_multiple_of(r.animation_every as u64) {
        acc.frames.pop();
    }
}

/// A checkpoint written for scene text `old` may continue under `new` only if the two differ in
/// `run.periods` alone (a longer run: the run is extended); comments and layout are no change.
/// Otherwise an error naming the changed key. The run's `run.periods` in `old`.
pub fn check_extension(old: &str, new: &str, ckpt: &Path) -> Result<f64> {
    let refuse = |key: String| {
        Error::invalid(
            &key,
            format!(
                "the scene changed since {} was written (only run.periods may change, to extend the run): \
                 restore it, or start over with --fresh",
                ckpt.display()
            ),
        )
    };
    let before = Scene::from_toml(old, &ckpt.display().to_string())?;
    let mut same = Scene::from_toml(new, "scene")?;
    same.run.periods = before.run.periods;
    let (a, b) = (serde_json::to_value(&before), serde_json::to_value(&same));
    match (a, b) {
        (Ok(a), Ok(b)) => match crate::spec_file::changed_key(&a, &b) {
            None => Ok(before.run.periods),
            Some(k) => Err(refuse(k)),
        },
        _ => Err(refuse("(the scene)".into())),
    }
}

fn with_amp(sc: &Scene) -> f64 {
    sc.setup().map(|s| s.amp).unwrap_or(0.0)
}

fn summary<S: Solver>(sys: &System<S>, acc: &Acc, ev0: u64, clock: Instant, finished: bool) -> Summary {
    let secs = clock.elapsed().as_secs_f64();
    let ev = sys.counts.events - ev0;
    Summary {
        samples: acc.rows.len() as u64,
        events: sys.counts.events,
        seconds: secs,
        events_per_second: ev as f64 / secs.max(1e-9),
        mean_contrast: if acc.n_avg > 0 { acc.contrast_sum / acc.n_avg as f64 } else { f64::NAN },
        averaged_samples: acc.n_avg,
        finished,
        untouched: false,
    }
}

/// An extended-XYZ frame (OVITO: species, id, positions, velocities, spins, radius), the grains
/// in the order `order` (their labels: `System::by_label`), each with its id 1, 2, … in that
/// order: OVITO's particle identifier, the same grain's from frame to frame.
pub fn xyz_frame(snap: &[([f64; 3], [f64; 3], [f64; 3])], order: &[u32], lx: f64, ly: f64, hz: f64, t: f64) -> String {
    let mut s = Vec::with_capacity(snap.len() * 120 + 300);
    let _ = write_xyz(&mut s, snap, order, lx, ly, hz, t);
    String::from_utf8(s).unwrap_or_default()
}

/// [`xyz_frame`] written to `w` line by line (no copy of the frame in memory).
#[allow(clippy::too_many_arguments)]
fn write_xyz(
    w: &mut (impl std::io::Write + ?Sized),
    snap: &[([f64; 3], [f64; 3], [f64; 3])],
    order: &[u32],
    lx: f64,
    ly: f64,
    hz: f64,
    t: f64,
) -> std::io::Result<()> {
    writeln!(w, "{}", snap.len())?;
    writeln!(
        w,
        "Lattice=\"{lx} 0.0 0.0 0.0 {ly} 0.0 0.0 0.0 {hz}\" Origin=\"0.0 0.0 {}\" \
         Properties=species:S:1:id:I:1:pos:R:3:velo:R:3:omega:R:3:radius:R:1 Time={t} pbc=\"T T F\"",
        -0.5 * hz
    )?;
    for (id, &i) in order.iter().enumerate() {
        let (r, v, s) = &snap[i as usize];
        writeln!(
            w,
            "G {} {} {} {} {} {} {} {} {} {} 0.5",
            id + 1,
            r[0],
            r[1],
            r[2],
            v[0],
            v[1],
            v[2],
            s[0],
            s[1],
            s[2]
        )?;
    }
    Ok(())
}

/// An extended-XYZ frame file, written atomically (a temporary, then a rename).
fn write_xyz_file(
    path: &Path,
    snap: &[([f64; 3], [f64; 3], [f64; 3])],
    order: &[u32],
    lx: f64,
    ly: f64,
    hz: f64,
    t: f64,
) -> Result<()> {
    crate::output::write_atomic_with(path, |w| write_xyz(w, snap, order, lx, ly, hz, t))
}

fn write_tables(out: &Path, acc: &Acc, ns: usize, sc: &Scene) -> Result<()> {
    let mut s = String::with_capacity(acc.rows.len() * 160);
    let _ = writeln!(s, "{CSV_HEADER}");
    for r in &acc.rows {
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            r.k, r.t, r.events, r.pair, r.wall, r.e_h, r.e_v, r.e_rot, r.riding, r.n_max, r.n_min, r.contrast,
        );
        // a contrast over fewer than two strips, a1² of one grain: undefined, an empty field
        for x in [r.c_widths[0], r.c_widths[1], r.c_widths[2], r.c_widths[3], r.a1_sq] {
            push_num(&mut s, x);
        }
        s.push('\n');
    }
    write_atomic(&out.join("timeseries.csv"), s.as_bytes())?;
    let w = sc.bx.lx / ns as f64;
    let mut p = String::from("x_center,area_density\n");
    for (k, v) in acc.profile_sum.iter().enumerate() {
        // empty until the warm-up is over (no sample averaged yet)
        let mean = if acc.n_avg > 0 { format!("{}", v / acc.n_avg as f64) } else { String::new() };
        let _ = writeln!(p, "{},{}", (k as f64 + 0.5) * w, mean);
    }
    write_atomic(&out.join("profile.csv"), p.as_bytes())
}

fn write_contrast_plot(out: &Path, acc: &Acc, name: &str, sc: &Scene) -> Result<()> {
    let pts: Vec<(f64, f64)> = acc.rows.iter().map(|r| (r.t, r.contrast)).collect();
    // the run's whole span (a run cut short, or with one sample, keeps a readable time axis)
    let tmax = pts.last().map_or(0.0, |p| p.0).max(sc.run.periods);
    let tmax = if tmax > 0.0 { tmax } else { 1.0 };
    let series =
        [render::Series { label: String::new(), color: [20, 60, 160], points: pts, style: render::Style::Line }];
    render::xy_plot(
        &out.join("contrast.png"),
        &format!("{name}: contrast c(t), N = {}, strips {} σ", sc.grains.n, sc.run.strip_width),
        &render::Axis::new("t (periods)", 0.0, tmax),
        &render::Axis::new("c", 0.0, 1.0),
        &series,
    )
}

/// The animated top view `animation.png`: one frame per `run.animation_every` samples and the
/// last, each titled with its time and contrast, 0.1 s a frame.
fn write_animation(out: &Path, acc: &Acc, name: &str, sc: &Scene, periodic: bool) -> Result<()> {
    let t_unit = if periodic { " T" } else { "" };
    let frames: Vec<render::Frame> = acc
        .frames
        .iter()
        .map(|f| render::Frame {
            title: format!("{name}: t = {:.0}{t_unit}, c = {:.3}", f.t, f.c),
            discs: f.discs.clone(),
        })
        .collect();
    render::animated_top_view(&out.join("animation.png"), sc.bx.lx, sc.bx.ly, &frames, 100)
}

fn write_summary<S: Solver>(out: &Path, sys: &System<S>, s: &Summary, sc: &Scene, acc: &Acc) -> Result<()> {
    let c = &sys.counts;
    // the other contrast measures over the same samples as mean_contrast (t ≥ warm-up)
    let avg: Vec<&Row> = acc.rows.iter().filter(|r| r.t >= sc.run.warmup).collect();
    let mean = |f: &dyn Fn(&Row) -> f64| avg.iter().map(|r| f(r)).sum::<f64>() / avg.len().max(1) as f64;
    let mut by_width = serde_json::Map::new();
    for (j, name) in STRIP_WIDTH_NAMES.iter().enumerate() {
        by_width.insert(name.to_string(), serde_json::json!(mean(&|r| r.c_widths[j])));
    }
    // undefined (null) where each sample's is: a width fitting once in the box, one grain
    let m1 = mean(&|r| r.a1_sq);
    let a1 = if m1.is_finite() { m1.max(0.0).sqrt() } else { f64::NAN };
    let j = serde_json::json!({
        "n": sc.grains.n,
        "n_over_n_monolayer": sc.grains.n as f64 / (1.054 * sc.bx.lx * sc.bx.ly),
        "periods": sc.run.periods,
        "warmup": sc.run.warmup,
        "mean_contrast": s.mean_contrast,
        "mean_contrast_by_strip_width": by_width,
        "a1": a1,
        "averaged_samples": s.averaged_samples,
        "events": c.events,
        "seconds_this_invocation": s.seconds,
        "events_per_second": s.events_per_second,
        "pair_collisions": c.pair,
        "pair_stick": c.pair_stick,
        "pair_slide": c.pair_slide,
        "pair_tc_elastic": c.pair_tc,
        "pair_riding": c.pair_riding,
        "pair_graze": c.pair_graze,
        "pair_pressed_valve": c.pair_pressed,
        "enduring_contacts": c.lean,
        "enduring_contacts_shared": c.lean_shared,
        "contact_network_kicks": c.lean_network,
        "wall_bottom": c.wall_bottom,
        "wall_top": c.wall_top,
        "wall_stick": c.wall_stick,
        "wall_slide": c.wall_slide,
        "ride": c.ride,
        "wall_settle": c.wall_settle,
        "wedge": c.wedge,
        "release": c.release,
        "cell_crossings": c.cross,
        "horizon_rechecks": c.horizon,
        "stale": c.stale,
        "search_rechecks": c.recheck,
        "max_overlap_at_collision": c.max_overlap,
    });
    let text = serde_json::to_string_pretty(&j).unwrap_or_default();
    write_atomic(&out.join("summary.json"), text.as_bytes())
}

/// The tables so far and the checkpoint (the system, then the run's own state).
fn save<S: Solver>(
    out: &Path,
    ckpt: &Path,
    sys: &System<S>,
    text: &str,
    acc: &Acc,
    ns: usize,
    sc: &Scene,
) -> Result<()> {
    // the checkpoint first: a table that cannot be written then loses no work
    checkpoint::write_streamed(ckpt, |e| {
        checkpoint::encode(sys, text, e);
        encode_acc(acc, e);
    })?;
    write_tables(out, acc, ns, sc)
}

fn encode_acc(a: &Acc, e: &mut Enc) {
    e.u64(a.next);
    e.u64(a.rows.len() as u64);
    for r in &a.rows {
        for x in r.to_f64() {
            e.f64(x);
        }
    }
    e.u64(a.profile_sum.len() as u64);
    for &x in &a.profile_sum {
        e.f64(x);
    }
    e.u64(a.n_avg);
    e.f64(a.contrast_sum);
    // animation frames last, so checkpoints of runs without them read as before
    if !a.frames.is_empty() {
        e.u64(a.frames.len() as u64);
        for f in &a.frames {
            e.f64(f.t);
            e.f64(f.c);
            e.u64(f.discs.len() as u64);
            for d in &f.discs {
                e.f64(d.0);
                e.f64(d.1);
                e.u64(d.2 as u64);
            }
        }
    }
}

fn decode_acc(d: &mut Dec, ns: usize) -> Result<Acc> {
    let next = d.u64()?;
    let nr = d.u64()? as usize;
    let mut rows = Vec::with_capacity(nr.min(d.remaining() / (8 * ROW_F64)));
    for _ in 0..nr {
        let mut a = [0.0; ROW_F64];
        for x in &mut a {
            *x = d.f64()?;
        }
        rows.push(Row::from_f64(&a));
    }
    let np = d.u64()? as usize;
    if np != ns {
        return Err(Error::invalid("checkpoint", "strip count differs from the scene"));
    }
    let mut profile_sum = vec![0.0; np];
    for x in &mut profile_sum {
        *x = d.f64()?;
    }
    let (n_avg, contrast_sum) = (d.u64()?, d.f64()?);
    let mut frames = Vec::new();
    if d.remaining() > 0 {
        let nf = d.u64()?;
        for _ in 0..nf {
            let (t, c, ng) = (d.f64()?, d.f64()?, d.u64()?);
            let mut discs = Vec::new();
            for _ in 0..ng {
                discs.push((d.f64()?, d.f64()?, d.u64()? != 0));
            }
            frames.push(AnimFrame { t, c, discs });
        }
    }
    Ok(Acc { frames, next, rows, profile_sum, n_avg, contrast_sum })
}
