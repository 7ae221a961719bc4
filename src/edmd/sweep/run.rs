//! Running a contrast sweep: points in parallel (rayon, one thread per point), each row appended
//! to `CSV.partial` as its point finishes (nothing lost on a kill), the final CSV sorted by point
//! index so its bytes depend neither on the thread count nor on sharding. Wall times go to a
//! sidecar `*.timing.csv`.
use super::spec::{value_text, Resolved};
use super::table::{check_figures, header, push_num, read_csv, row, table_text, write_table, RowCheck};
use crate::edmd::batch::{self, BatchOpts};
use crate::error::{Error, Result};
use crate::output::{file_key, partial_path};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Columns of the timing sidecar (and the extra columns of the partial file).
/// events_per_cpu_second = events / cpu_seconds (the thread's own CPU time, so it does not
/// depend on how busy the machine is; both empty where the OS gives no thread CPU time).
pub const TIMING_COLUMNS: [&str; 3] = ["wall_seconds", "cpu_seconds", "events_per_cpu_second"];

impl Resolved {
    /// Everything checked before any work: each axis key alone, then every point's scene, then
    /// figure columns exist and no figure overwrites another output (of the spec's own `out`;
    /// [`check_outputs`] adds those of another CSV), then the placement of the grains for each
    /// distinct (N, box).
    pub fn validate(&self, points: &[u64]) -> Result<()> {
        self.check_scenes()?;
        check_figures(self)?;
        check_outputs(self, &default_csv(self, None), "out", &[])?;
        self.check_placements(points)
    }
}

/// The files a sweep writes for `csv`, each with what it is: the CSV, its timing sidecar, its
/// partial file, its spec record and the partial record, its lock.
fn outputs_of(csv: &Path) -> Vec<(PathBuf, &'static str)> {
    let rec = spec_record(csv);
    vec![
        (csv.to_path_buf(), "the sweep's CSV"),
        (timing_path(csv), "the sweep's timing sidecar"),
        (partial_path(csv), "the sweep's partial file"),
        (crate::output::seal_path(&partial_path(csv)), "the seal of the sweep's partial file"),
        (partial_path(&rec), "the sweep's partial spec record"),
        (rec, "the sweep's spec record"),
        (crate::output::lock_path(csv), "the sweep's lock file"),
    ]
}

/// Refuse, naming `csv_key`, a sweep CSV whose files the run could not create
/// ([`crate::output::check_writable`]): every file the run creates beside it (the rows and their
/// seal, rewritten through a stage on resume; the spec marker and record; the final files'
/// temporaries; the lock), in a directory where a file can be made.
pub fn check_csv_writable(csv_key: &str, csv: &Path) -> Result<()> {
    let (part, rec) = (partial_path(csv), spec_record(csv));
    let files = [
        partial_path(&crate::output::seal_path(&part)),
        part,
        partial_path(&rec),
        crate::output::final_tmp_path(&rec),
        crate::output::final_tmp_path(csv),
        crate::output::final_tmp_path(&timing_path(csv)),
        crate::output::lock_path(csv),
    ];
    crate::output::check_writable(csv_key, csv.parent().unwrap_or(Path::new("")), &files)
}

/// No two outputs of a sweep are one file: each figure differs from every other figure, from
/// the files written for `csv` and for the spec's own prefix (shards included), from the trace
/// files and from the files in `keep` (inputs: the spec, the scene file, shards to merge); and
/// `csv` (named `csv_key`) and its sidecars differ from the files in `keep`. Errors name the key.
pub fn check_outputs(r: &Resolved, csv: &Path, csv_key: &str, keep: &[(&str, &Path)]) -> Result<()> {
    let mut keep: Vec<(PathBuf, String)> = keep.iter().map(|(w, p)| (file_key(p), w.to_string())).collect();
    if let Some(sf) = &r.scene_file {
        keep.push((file_key(Path::new(sf)), format!("the scene file ({sf})")));
    }
    for (o, what) in outputs_of(csv) {
        let k = file_key(&o);
        if let Some((_, w)) = keep.iter().find(|(p, _)| *p == k) {
            let whose = if o == csv { String::new() } else { format!(" ({what} {})", o.display()) };
            return Err(Error::invalid(csv_key, format!("`{}`{whose} is {w}: it would be overwritten", csv.display())));
        }
    }
    let mut outs: Vec<(PathBuf, String)> = Vec::new();
    for c in [csv.to_path_buf(), default_csv(r, None)] {
        for (o, what) in outputs_of(&c) {
            outs.push((file_key(&o), format!("{what} {}", o.display())));
        }
    }
    let prefix = file_key(Path::new(&r.out)).display().to_string();
    if let Some(t) = &r.trace {
        // before any point runs: the traced points' files go there
        crate::output::check_dir("trace.dir", Path::new(&t.dir))?;
    }
    let trace = r.trace.as_ref().map(|t| (file_key(Path::new(&t.dir)), t.dir.clone()));
    let mut figs: Vec<PathBuf> = Vec::new();
    for (k, f) in r.figures.iter().enumerate() {
        let key = format!("figure[{k}].file");
        let p = file_key(Path::new(&f.file));
        let clash = |m: String| Err(Error::invalid(&key, format!("`{}` {m}", f.file)));
        if let Some(j) = figs.iter().position(|q| *q == p) {
            return clash(format!("is also figure[{j}].file: one would overwrite the other"));
        }
        if let Some((_, w)) = outs.iter().chain(&keep).find(|(q, _)| *q == p) {
            return clash(format!("is {w}: the figure would overwrite it"));
        }
        if p.display().to_string().starts_with(&format!("{prefix}.shard-")) {
            return clash(format!("is named like a shard CSV of `out` = \"{}\"", r.out));
        }
        if let Some((dir, name)) = &trace {
            let traced = p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("point_"));
            if traced && p.parent() == Some(dir.as_path()) {
                return clash(format!("is named like a trace output in trace.dir = \"{name}\""));
            }
        }
        figs.push(p);
    }
    Ok(())
}

/// A sweep's CSV (named `key` in errors) is a regular file, a new one, or a link to either: it is
/// read back to resume or redraw, so a FIFO, device or `/dev`, `/proc` path is refused before
/// any work (reading a FIFO would wait for a writer for ever).
pub fn check_csv_target(key: &str, csv: &Path) -> Result<()> {
    match crate::output::check_target(key, csv)? {
        crate::output::Target::File => Ok(()),
        crate::output::Target::Stream => Err(Error::invalid(
            key,
            format!(
                "{} is a stream (a FIFO, device or /dev, /proc path): a sweep resumes from its CSV, which must be a regular file (or a link to one)",
                csv.display()
            ),
        )),
    }
}

/// How to run a sweep.
#[derive(Debug, Clone, Default)]
pub struct SweepOpts {
    /// Output CSV (the timing sidecar sits next to it).
    pub csv: PathBuf,
    /// Run the points with index % n == k.
    pub shard: Option<(u64, u64)>,
    /// Discard a partial run instead of resuming it.
    pub fresh: bool,
    /// Stop (as if killed) once this many points have started in this invocation (tests).
    pub stop_after: Option<usize>,
}

#[derive(Debug, Clone)]
pub struct SweepSummary {
    pub csv: PathBuf,
    pub timing: PathBuf,
    /// points of this shard
    pub points: u64,
    /// points already in the partial file at the start
    pub resumed_from: u64,
    /// points run by this invocation
    pub ran: u64,
    /// events and summed per-point wall and CPU time of the points run here
    pub events: u64,
    pub point_seconds: f64,
    pub point_cpu_seconds: f64,
    pub seconds: f64,
    pub finished: bool,
    /// the CSV existed and no partial run: no row was run
    pub already_complete: bool,
    /// points done before whose trace the spec asks for and did not have: run again for it
    pub retraced: u64,
}

/// Default CSV of a sweep: PREFIX.csv, or PREFIX.shard-K-of-N.csv for a shard.
pub fn default_csv(r: &Resolved, shard: Option<(u64, u64)>) -> PathBuf {
    match shard {
        None => PathBuf::from(format!("{}.csv", r.out)),
        Some((k, n)) => PathBuf::from(format!("{}.shard-{k}-of-{n}.csv", r.out)),
    }
}

/// The timing sidecar of a CSV: X.csv → X.timing.csv.
pub fn timing_path(csv: &Path) -> PathBuf {
    let s = csv.to_string_lossy();
    PathBuf::from(match s.strip_suffix(".csv") {
        Some(stem) => format!("{stem}.timing.csv"),
        None => format!("{s}.timing.csv"),
    })
}

/// Parse "k/n" (0 ≤ k < n).
pub fn parse_shard(s: &str) -> Result<(u64, u64)> {
    let bad = || Error::invalid("--shard", format!("`{s}`: expected K/N with 0 ≤ K < N, e.g. 0/4"));
    let (a, b) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (u64, u64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Point indices of a shard, ascending.
pub fn shard_points(total: u64, shard: Option<(u64, u64)>) -> Vec<u64> {
    match shard {
        None => (0..total).collect(),
        Some((k, n)) => (k..total).step_by(n as usize).collect(),
    }
}

/// A key of a sweep's record (its partial run's marker, its spec record) as the spec file
/// names it: an axis is `axis[i].key` or `axis[i].values`, a key of the scene is the scene's own
/// (`run.periods`, whether the scene file or `[set]` gave it).
fn spec_key(k: &str) -> String {
    if let Some(rest) = k.strip_prefix("axes[") {
        if let Some((i, tail)) = rest.split_once(']') {
            return match tail {
                "[0]" => format!("axis[{i}].key"),
                t if t.starts_with("[1]") => format!("axis[{i}].values"),
                _ => format!("axis[{i}]"),
            };
        }
    }
    match k {
        "axes" => "axis (the number of axes)".to_string(),
        _ => k.strip_prefix("base.").unwrap_or(k).to_string(),
    }
}

fn marker_text(r: &Resolved, shard: Option<(u64, u64)>) -> String {
    let mut j = serde_json::json!({
        "seed": r.seed,
        "blocks": r.blocks,
        "y_strips": r.y_strips,
        "monolayer_density": r.monolayer_density,
        "max_events_per_point": r.max_events,
        "base": r.base,
        "axes": r.axes,
        "shard": shard,
    });
    if r.same_seed {
        // only when set, so that the markers of existing partial sweeps still match
        j["same_seed"] = serde_json::Value::Bool(true);
    }
    // both change the rows (how long a point runs on, c_rand); recorded only where a spec sets
    // them, as same_seed, so that markers written without them still match specs without them
    if let Some(m) = r.max_periods {
        j["max_periods"] = serde_json::json!(m);
    }
    if r.random_samples != 100 {
        j["random_samples"] = serde_json::json!(r.random_samples);
    }
    serde_json::to_string_pretty(&j).unwrap_or_default()
}

/// The record of what a finished sweep or shard CSV was run with (the resolved spec as JSON):
/// X.csv.spec.
pub fn spec_record(csv: &Path) -> PathBuf {
    PathBuf::from(format!("{}.spec", csv.display()))
}

/// Compare a shard's spec record with the spec about to merge it: the first differing key.
fn check_record(r: &Resolved, csv: &Path) -> Result<()> {
    let name = csv.display().to_string();
    let rec = spec_record(csv);
    let text = crate::output::read_side(&rec)?.ok_or_else(|| {
        Error::invalid(
            &name,
            format!("no spec record {} next to it (a shard that `sweep --shard` did not finish?)", rec.display()),
        )
    })?;
    let unshard = |mut v: serde_json::Value| {
        if let Some(o) = v.as_object_mut() {
            o.remove("shard");
        }
        v
    };
    let old = serde_json::from_str(&text)
        .map(unshard)
        .map_err(|_| Error::invalid(&name, format!("its spec record {} is corrupt", rec.display())))?;
    let new = serde_json::from_str(&marker_text(r, None)).map(unshard).unwrap_or_default();
    match crate::spec_file::changed_key(&old, &new).map(|k| spec_key(&k)) {
        None => Ok(()),
        Some(k) => {
            Err(Error::invalid(&name, format!("was run with another `{k}` than this spec gives (another spec?)")))
        }
    }
}

/// Which points belong to this run: index < total and in the shard.
#[derive(Debug, Clone, Copy)]
struct Members {
    total: u64,
    shard: Option<(u64, u64)>,
}

impl Members {
    fn contains(&self, i: u64) -> bool {
        i < self.total && self.shard.is_none_or(|(k, n)| i % n == k)
    }
}

/// Complete rows of a partial file, by index: (byte offset, length) — 12 bytes per point, so
/// resuming and sorting a long sweep stays small. A torn last line is cut off the file.
fn scan_partial(r: &Resolved, tmp: &Path, head: &str, members: Members) -> Result<BTreeMap<u64, (u64, u32)>> {
    let mut rd = BufReader::new(crate::output::open_regular(tmp)?);
    let mut line = String::new();
    let mut good = 0u64;
    let mut rows = BTreeMap::new();
    let mut first = true;
    let check = RowCheck::new(head);
    let name = tmp.display().to_string();
    let mut lineno = 0usize;
    loop {
        line.clear();
        let k = rd.read_line(&mut line).map_err(|e| Error::io(tmp.display(), e))?;
        if k == 0 || !line.ends_with('\n') {
            break;
        }
        let l = line.trim_end_matches('\n');
        lineno += 1;
        if first {
            if l != head {
                return Err(Error::invalid(&name, "partial output has another header; rerun with --fresh"));
            }
            first = false;
        } else {
            // a field that is not what its column holds (NaN, inf, text) is never resumed
            check.check(l).map_err(|m| {
                Error::invalid(&format!("{name} line {lineno}"), format!("{m}; rerun with --fresh to discard it"))
            })?;
            let idx: Option<u64> = l.split(',').next().and_then(|s| s.parse().ok());
            // an edited row (another point's parameters or seed) or a repeated point is refused
            let idx = idx.filter(|i| members.contains(*i));
            let ok = match idx {
                Some(i) => l.starts_with(&point_key(r, i)?) && !rows.contains_key(&i),
                None => false,
            };
            let (Some(idx), true) = (idx, ok) else {
                return Err(Error::invalid(&name, format!("corrupt row `{l}`; rerun with --fresh")));
            };
            rows.insert(idx, (good, (k - 1) as u32));
        }
        good += k as u64;
    }
    if first {
        good = 0;
    }
    let f = OpenOptions::new().write(true).open(tmp).map_err(|e| Error::io(tmp.display(), e))?;
    f.set_len(good).map_err(|e| Error::io(tmp.display(), e))?;
    if first {
        let mut f = OpenOptions::new().append(true).open(tmp).map_err(|e| Error::io(tmp.display(), e))?;
        f.write_all(format!("{head}\n").as_bytes()).map_err(|e| Error::io(tmp.display(), e))?;
    }
    Ok(rows)
}

/// Stream the rows of the partial file in index order into the CSV and the timing sidecar.
fn finalise(tmp: &Path, rows: &BTreeMap<u64, (u64, u32)>, csv: &Path, timing: &Path, head: &str) -> Result<()> {
    use std::io::BufWriter;
    use std::os::unix::fs::FileExt;
    let src = crate::output::open_regular(tmp)?;
    // a link stays a link: the file it points to is replaced (created, where it dangles)
    let (csv, timing) = (&crate::output::final_file(csv)?, &crate::output::final_file(timing)?);
    let open = |p: &Path| -> Result<(PathBuf, BufWriter<File>)> {
        let t = crate::output::final_tmp_path(p);
        let f = File::create(&t).map_err(|e| Error::io(t.display(), e))?;
        Ok((t, BufWriter::with_capacity(1 << 16, f)))
    };
    let (ct, mut cw) = open(csv)?;
    let (tt, mut tw) = open(timing)?;
    let io = |e: std::io::Error| Error::io(csv.display(), e);
    writeln!(cw, "{head}").map_err(io)?;
    writeln!(tw, "index,{}", TIMING_COLUMNS.join(",")).map_err(io)?;
    let mut buf = Vec::new();
    for (idx, (off, len)) in rows {
        buf.resize(*len as usize, 0);
        src.read_exact_at(&mut buf, *off).map_err(|e| Error::io(tmp.display(), e))?;
        let l = std::str::from_utf8(&buf).map_err(|e| Error::io(tmp.display(), e))?;
        let cut = l.rmatch_indices(',').nth(TIMING_COLUMNS.len() - 1).map_or(l.len(), |m| m.0);
        writeln!(cw, "{}", &l[..cut]).map_err(io)?;
        writeln!(tw, "{idx}{}", &l[cut..]).map_err(io)?;
    }
    for (t, w, p) in [(tt, tw, timing), (ct, cw, csv)] {
        let f = w.into_inner().map_err(|e| Error::io(t.display(), e.error()))?;
        drop(f);
        std::fs::rename(&t, p).map_err(|e| Error::io(p.display(), e))?;
    }
    Ok(())
}

/// Progress of a sweep: points done of total, and the latest sample of a running point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub done: u64,
    pub total: u64,
    /// (point, sample k, last sample, events so far) — reported per sample
    pub sample: Option<(u64, u64, u64, u64)>,
}

/// Trace the points of `points` that the spec traces and that have no trace yet (a resumed or
/// finished sweep whose `trace.points` now names points run without one): each is run again for
/// its trace alone, and its row, the same whenever the point is run, stays as it is. The count
/// of points traced so.
fn retrace(r: &Resolved, points: &[u64], bopts: &BatchOpts) -> Result<u64> {
    let Some(t) = &r.trace else { return Ok(0) };
    let missing: Vec<u64> = points.iter().copied().filter(|&p| t.traces(p) && !super::plot::traced(t, p)).collect();
    missing.par_iter().with_max_len(1).try_for_each(|&p| -> Result<()> {
        let pt = r.point(p)?;
        let popts = BatchOpts { keep_series: true, snapshots: Some(t.snapshot_every), ..bopts.clone() };
        let b = batch::run_observed(&pt.scene, &popts, &|_, _, _| {})?;
        super::plot::write_trace(r, t, &pt, &b)
    })?;
    Ok(missing.len() as u64)
}

/// Run (or resume) a sweep; `progress` after every point and every sample.
pub fn run_sweep(r: &Resolved, opts: &SweepOpts, progress: &(dyn Fn(Progress) + Sync)) -> Result<SweepSummary> {
    let t0 = std::time::Instant::now();
    let points = shard_points(r.total(), opts.shard);
    r.validate(&points)?;
    check_csv_target("csv", &opts.csv)?;
    check_outputs(r, &opts.csv, "csv", &[])?;
    check_csv_writable("csv", &opts.csv)?;
    let csv = opts.csv.clone();
    let timing = timing_path(&csv);
    if let Some(dir) = csv.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
    }
    let _lock = crate::output::lock(&csv)?;
    let tmp = partial_path(&csv);
    let marker = partial_path(&PathBuf::from(format!("{}.spec", csv.display())));
    let mark = marker_text(r, opts.shard);
    let head = header(r).join(",");
    let head_partial = format!("{head},{}", TIMING_COLUMNS.join(","));
    let mut summary = SweepSummary {
        csv: csv.clone(),
        timing: timing.clone(),
        points: points.len() as u64,
        resumed_from: 0,
        ran: 0,
        events: 0,
        point_seconds: 0.0,
        point_cpu_seconds: 0.0,
        seconds: 0.0,
        finished: false,
        already_complete: false,
        retraced: 0,
    };
    let bopts = BatchOpts {
        blocks: r.blocks,
        y_strips: r.y_strips,
        keep_series: false,
        snapshots: None,
        max_events: r.max_events,
        max_periods: r.max_periods,
        random_samples: r.random_samples,
    };
    if opts.fresh {
        let _ = std::fs::remove_file(&tmp);
        let _ = std::fs::remove_file(&marker);
    } else if !tmp.exists() && csv.exists() {
        check_finished(r, &csv, &marker, &mark)?;
        // and it holds every point it was run for, each once (a row deleted since is missing)
        let members = Members { total: r.total(), shard: opts.shard };
        if let Some((n, want, missing)) = gaps(&read_rows_of(r, &csv)?, &members) {
            return Err(Error::invalid(
                &csv.display().to_string(),
                format!(
                    "{n} of {want} points present (missing e.g. {missing}): not the CSV this sweep wrote; --fresh runs \
                     it again"
                ),
            ));
        }
        summary.finished = true;
        summary.already_complete = true;
        summary.retraced = retrace(r, &points, &bopts)?;
        return Ok(summary);
    }
    let members = Members { total: r.total(), shard: opts.shard };
    let done = if tmp.exists() {
        let old = crate::output::read_side(&marker)?.unwrap_or_default();
        if old != mark {
            let key = match (serde_json::from_str(&old), serde_json::from_str(&mark)) {
                (Ok(o), Ok(n)) => crate::spec_file::changed_key(&o, &n).map(|k| spec_key(&k)),
                _ => None,
            };
            let what = match key {
                Some(k) => format!("a partial run of this output was made with another `{k}`"),
                None => "a partial run of another spec or shard is here".to_string(),
            };
            return Err(Error::invalid(
                &tmp.display().to_string(),
                format!("{what}; rerun with --fresh to discard it"),
            ));
        }
        crate::output::check_seal(&tmp)?;
        scan_partial(r, &tmp, &head_partial, members)?
    } else {
        // (whatever stood there is replaced: writing into a FIFO would wait for a reader)
        let _ = std::fs::remove_file(&marker);
        std::fs::write(&marker, &mark).map_err(|e| Error::io(marker.display(), e))?;
        drop(crate::output::SealedRows::create(&tmp, format!("{head_partial}\n").as_bytes())?);
        BTreeMap::new()
    };
    summary.resumed_from = done.len() as u64;
    let pending: Vec<u64> = points.iter().copied().filter(|p| !done.contains_key(p)).collect();
    drop(done);
    let total = points.len() as u64;
    let file = crate::output::SealedRows::reopen(&tmp)?;
    let sink = Mutex::new((file, summary.resumed_from, 0u64, 0.0f64, 0.0f64));
    let done_count = AtomicU64::new(summary.resumed_from);
    progress(Progress { done: summary.resumed_from, total, sample: None });
    let started = AtomicUsize::new(0);
    let stopped = AtomicU64::new(0);
    pending.par_iter().with_max_len(1).try_for_each(|&p| -> Result<()> {
        if opts.stop_after.is_some_and(|m| started.fetch_add(1, Ordering::SeqCst) >= m) {
            stopped.store(1, Ordering::SeqCst);
            return Ok(());
        }
        let pt = r.point(p)?;
        let observe = |k: u64, kt: u64, ev: u64| {
            progress(Progress { done: done_count.load(Ordering::Relaxed), total, sample: Some((p, k, kt, ev)) })
        };
        let traced = r.trace.as_ref().filter(|t| t.traces(p));
        let popts =
            BatchOpts { keep_series: traced.is_some(), snapshots: traced.map(|t| t.snapshot_every), ..bopts.clone() };
        let b = batch::run_observed(&pt.scene, &popts, &observe)?;
        if let Some(why) = &b.stall {
            // the point is kept, flagged truncated; its averages cover the samples taken
            // a full or closed stderr loses the warning, not the point (the row says truncated)
            let _ = writeln!(std::io::stderr(), "warning: point {p}: {why}");
        }
        if let Some(t) = r.trace.as_ref().filter(|t| t.traces(p)) {
            super::plot::write_trace(r, t, &pt, &b)?;
        }
        let mut line = row(r, p, &pt.values, &pt.scene, &b);
        push_num(&mut line, b.seconds);
        // empty where the OS gives no thread CPU time
        push_num(&mut line, b.cpu_seconds);
        // empty when the point took less CPU time than the clock resolves
        push_num(&mut line, if b.cpu_seconds > 0.0 { b.counts.events as f64 / b.cpu_seconds } else { f64::NAN });
        line.push('\n');
        let mut g = sink.lock().map_err(|_| Error::invalid("sweep", "a worker panicked"))?;
        g.0.append(line.as_bytes())?;
        g.1 += 1;
        g.2 += b.counts.events;
        g.3 += b.seconds;
        g.4 += b.cpu_seconds;
        done_count.store(g.1, Ordering::Relaxed);
        progress(Progress { done: g.1, total, sample: None });
        Ok(())
    })?;
    let (file, ndone, events, secs, cpu) =
        sink.into_inner().map_err(|_| Error::invalid("sweep", "a worker panicked"))?;
    drop(file);
    summary.ran = ndone - summary.resumed_from;
    summary.events = events;
    summary.point_seconds = secs;
    summary.point_cpu_seconds = cpu;
    summary.seconds = t0.elapsed().as_secs_f64();
    if stopped.load(Ordering::SeqCst) == 1 {
        return Ok(summary);
    }
    // all points are in the partial file: sort into the final CSV and the timing sidecar
    let rows = scan_partial(r, &tmp, &head_partial, members)?;
    // points done before this invocation that the spec traces now (trace.points changed)
    summary.retraced = retrace(r, &points, &bopts)?;
    if rows.len() != points.len() {
        return Err(Error::invalid(
            &tmp.display().to_string(),
            format!("{} of {} points present", rows.len(), points.len()),
        ));
    }
    // a finished CSV keeps what it was run with (for `merge --spec`, and for a rerun of an
    // edited spec to be refused by name), written before the CSV: a kill in between leaves the
    // partial file, and the next run finishes again
    // (through a temporary of its own: the record's `.partial` name is the marker's)
    let rec = spec_record(&csv);
    let rec_tmp = PathBuf::from(format!("{}.final.tmp", rec.display()));
    std::fs::write(&rec_tmp, &mark).map_err(|e| Error::io(rec_tmp.display(), e))?;
    std::fs::rename(&rec_tmp, &rec).map_err(|e| Error::io(rec.display(), e))?;
    finalise(&tmp, &rows, &csv, &timing, &head)?;
    let _ = std::fs::remove_file(&tmp);
    let _ = std::fs::remove_file(crate::output::seal_path(&tmp));
    let _ = std::fs::remove_file(&marker);
    summary.finished = true;
    Ok(summary)
}

/// A finished CSV found where the sweep would write: it must be this spec's. Its spec record
/// is compared key by key; a shard killed as it finished, before it kept its record, has the
/// partial record instead, which is kept when it matches; a CSV with neither (written before
/// records were kept for unsharded runs) is checked row by row ([`read_rows_of`]).
fn check_finished(r: &Resolved, csv: &Path, marker: &Path, mark: &str) -> Result<()> {
    let name = csv.display().to_string();
    let rec = spec_record(csv);
    let differs = |old: &str| -> Option<String> {
        match (serde_json::from_str(old), serde_json::from_str(mark)) {
            (Ok(o), Ok(n)) => crate::spec_file::changed_key(&o, &n).map(|k| spec_key(&k)),
            _ => Some("(an unreadable spec record)".to_string()),
        }
    };
    let refuse = |k: String| {
        Error::invalid(
            &name,
            format!("is complete but was run with another `{k}` than this spec gives; --fresh runs it again"),
        )
    };
    if let Some(old) = crate::output::read_side(&rec)? {
        if let Some(k) = differs(&old) {
            return Err(refuse(k));
        }
        // what a kill at the end of the finish left behind (the CSV and its record are whole)
        let _ = std::fs::remove_file(marker);
        let _ = std::fs::remove_file(crate::output::seal_path(&partial_path(csv)));
        return Ok(());
    }
    if let Some(old) = crate::output::read_side(marker)? {
        if let Some(k) = differs(&old) {
            return Err(refuse(k));
        }
        return std::fs::rename(marker, &rec).map_err(|e| Error::io(rec.display(), e));
    }
    read_rows_of(r, csv).map(|_| ())
}

/// The columns a row of point `idx` starts with: index, axis values, N, N/N_monolayer, seed.
fn point_key(r: &Resolved, idx: u64) -> Result<String> {
    let pt = r.point(idx)?;
    let n = pt.scene.grains.n;
    let mut key = format!("{idx}");
    for v in &pt.values {
        let _ = write!(key, ",{}", value_text(v));
    }
    let _ = write!(key, ",{n},{},{},", n as f64 / r.n_monolayer(&pt.scene), r.seed_of(idx));
    Ok(key)
}

/// Read a sweep CSV written for `r`: its columns are the spec's, and every row's point is in
/// the spec's grid with the index, axis values, N, N/N_monolayer and seed the spec gives (a CSV
/// of another spec or seed differs in one of them). Its rows by point index.
fn read_rows_of(r: &Resolved, csv: &Path) -> Result<BTreeMap<u64, String>> {
    let name = csv.display().to_string();
    let (h, rows) = read_csv(csv)?;
    if h != header(r).join(",") {
        return Err(Error::invalid(&name, "its columns are not those of this sweep spec (another spec?)"));
    }
    for (&idx, l) in &rows {
        if idx >= r.total() {
            return Err(Error::invalid(&name, format!("point {idx} is not in this sweep ({} points)", r.total())));
        }
        let key = point_key(r, idx)?;
        if !l.starts_with(&key) {
            return Err(Error::invalid(
                &name,
                format!("point {idx} was run with other parameters or another seed than this spec gives (`{key}…`)"),
            ));
        }
    }
    Ok(rows)
}

/// Check shard CSVs against the sweep they claim to come from, before merging: their rows
/// ([`read_rows_of`]) and their spec records.
pub fn check_shards(r: &Resolved, inputs: &[PathBuf]) -> Result<()> {
    for p in inputs {
        read_rows_of(r, p)?;
        check_record(r, p)?;
    }
    Ok(())
}

/// Check a finished sweep's CSV against its spec before figures are drawn from it (`--plot-only`):
/// its rows ([`read_rows_of`]) are exactly the points of the spec's grid.
pub fn check_complete(r: &Resolved, csv: &Path) -> Result<()> {
    let name = csv.display().to_string();
    if !csv.exists() {
        return Err(Error::invalid(&name, "does not exist: run the sweep first (--plot-only draws from its CSV)"));
    }
    let members = Members { total: r.total(), shard: None };
    if let Some((n, want, missing)) = gaps(&read_rows_of(r, csv)?, &members) {
        return Err(Error::invalid(&name, format!("{n} of {want} points present; missing e.g. {missing}")));
    }
    Ok(())
}

/// Whether `rows` are not exactly the points of `members`: the rows present, the points
/// wanted and up to ten of the missing indices.
fn gaps<T>(rows: &BTreeMap<u64, T>, members: &Members) -> Option<(usize, usize, String)> {
    let want = (0..members.total).filter(|&i| members.contains(i)).count();
    if rows.len() == want && rows.keys().all(|&i| members.contains(i)) {
        return None;
    }
    let missing: Vec<String> = (0..members.total)
        .filter(|&k| members.contains(k) && !rows.contains_key(&k))
        .take(10)
        .map(|k| k.to_string())
        .collect();
    Some((rows.len(), want, missing.join(" ")))
}

#[derive(Debug, Clone)]
pub struct MergeSummary {
    pub rows: u64,
    pub timing: Option<PathBuf>,
    /// The merged CSV's text where `out` is a stream (a FIFO, device or `/dev/stdout`), which
    /// cannot be read back: figures are drawn from it. No timing sidecar is written then.
    pub streamed: Option<String>,
    /// Every input had a timing sidecar, but `out` is a stream: none was written.
    pub timing_dropped: bool,
}

/// What a shard's spec record gives its rows (the fields of [`marker_text`]).
#[derive(serde::Deserialize)]
struct Record {
    seed: u64,
    blocks: usize,
    y_strips: bool,
    monolayer_density: f64,
    max_events_per_point: Option<u64>,
    base: toml::Table,
    axes: Vec<(String, Vec<toml::Value>)>,
    shard: Option<(u64, u64)>,
    #[serde(default)]
    same_seed: bool,
    max_periods: Option<f64>,
    #[serde(default = "default_random_samples")]
    random_samples: u64,
}

fn default_random_samples() -> u64 {
    100
}

/// The sweep (and shard) the spec record of `csv` describes, where it has one: all its rows
/// depend on (no title, figures or trace).
fn record_sweep(csv: &Path) -> Result<Option<(Resolved, Members)>> {
    let rec = spec_record(csv);
    let Some(text) = crate::output::read_side(&rec)? else { return Ok(None) };
    let corrupt =
        || Error::invalid(&csv.display().to_string(), format!("its spec record {} is corrupt", rec.display()));
    let v: Record = serde_json::from_str(&text).map_err(|_| corrupt())?;
    if v.axes.iter().any(|a| a.1.is_empty()) || v.shard.is_some_and(|(k, n)| k >= n) {
        return Err(corrupt());
    }
    let r = Resolved {
        title: String::new(),
        out: String::new(),
        seed: v.seed,
        blocks: v.blocks,
        y_strips: v.y_strips,
        same_seed: v.same_seed,
        monolayer_density: v.monolayer_density,
        max_events: v.max_events_per_point,
        max_periods: v.max_periods,
        random_samples: v.random_samples,
        base: v.base,
        axes: v.axes,
        scene_file: None,
        figures: Vec::new(),
        trace: None,
    };
    let members = Members { total: r.total(), shard: v.shard };
    Ok(Some((r, members)))
}

/// The rows of an input to merge, each checked against the spec record next to it where there
/// is one: the columns it gives, every row a point of its shard with the index, axis values, N,
/// N/N_monolayer and seed it gives. An error names the file and the line.
fn read_input(p: &Path) -> Result<(String, BTreeMap<u64, String>)> {
    let (h, rows) = super::table::read_csv_lines(p)?;
    let name = p.display().to_string();
    if let Some((r, members)) = record_sweep(p)? {
        let rec = spec_record(p);
        if h != header(&r).join(",") {
            return Err(Error::invalid(
                &name,
                format!("its columns are not those its spec record {} gives", rec.display()),
            ));
        }
        for (&idx, (line, l)) in &rows {
            let at = format!("{name} line {line}");
            if !members.contains(idx) {
                let of = match members.shard {
                    Some((k, n)) => format!("shard {k} of {n} of the {} points", members.total),
                    None => format!("the {} points", members.total),
                };
                return Err(Error::invalid(
                    &at,
                    format!("point {idx} is not one of {of} its spec record {} gives", rec.display()),
                ));
            }
            let key = point_key(&r, idx).map_err(|e| Error::invalid(&at, format!("its spec record: {e}")))?;
            if !l.starts_with(&key) {
                return Err(Error::invalid(
                    &at,
                    format!(
                        "the row of point {idx} is not the point its spec record {} gives (`{key}…`)",
                        rec.display()
                    ),
                ));
            }
        }
    }
    Ok((h, rows.into_iter().map(|(k, (_, l))| (k, l)).collect()))
}

/// Without the spec: the point count of the sweep the inputs' spec records describe, when every
/// input has one (`sweep --shard` writes it as a shard finishes). The records must agree but for
/// their shard, name one shard count N, and together hold every shard 0..N−1 once: a missing
/// shard, even the last, or shards of two different splits are refused by name.
fn expect_from_records(inputs: &[PathBuf]) -> Result<Option<u64>> {
    let mut first: Option<(String, serde_json::Value)> = None;
    let mut shards: Vec<(u64, u64, String)> = Vec::new();
    for p in inputs {
        let name = p.display().to_string();
        let Some(text) = crate::output::read_side(&spec_record(p))? else {
            return Ok(None);
        };
        let mut v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|_| Error::invalid(&name, format!("its spec record {} is corrupt", spec_record(p).display())))?;
        let shard = v.as_object_mut().and_then(|o| o.remove("shard")).unwrap_or_default();
        match shard.as_array().map(|a| a.iter().map(|x| x.as_u64()).collect::<Vec<_>>()).as_deref() {
            Some([Some(k), Some(n)]) if k < n => shards.push((*k, *n, name.clone())),
            _ => return Ok(None),
        }
        match &first {
            None => first = Some((name, v)),
            Some((n0, v0)) => {
                if let Some(k) = crate::spec_file::changed_key(v0, &v).map(|k| spec_key(&k)) {
                    return Err(Error::invalid(&name, format!("was run with another `{k}` than {n0}")));
                }
            }
        }
    }
    let Some((_, v)) = first else { return Ok(None) };
    let (_, n, name0) = &shards[0];
    if let Some((k, m, name)) = shards.iter().find(|s| s.1 != *n) {
        return Err(Error::invalid(name, format!("is shard {k} of {m}, {name0} one of {n}")));
    }
    let have: BTreeSet<u64> = shards.iter().map(|s| s.0).collect();
    let missing: Vec<String> = (0..*n).filter(|k| !have.contains(k)).take(10).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        return Err(Error::invalid("merge", format!("shard {} missing (--shard K/N of its sweep)", missing.join(" "))));
    }
    let total = v.get("axes").and_then(|a| a.as_array()).map(|axes| {
        axes.iter().map(|a| a.get(1).and_then(|vals| vals.as_array()).map_or(0, |vals| vals.len() as u64)).product()
    });
    Ok(total)
}

/// Join shard CSVs into the CSV an unsharded run writes (and their timing sidecars, when every
/// input has one). `expect`: the sweep's point count, checked when given; otherwise the
/// indices must be 0..=max without gaps.
pub fn merge(inputs: &[PathBuf], out: &Path, expect: Option<u64>) -> Result<MergeSummary> {
    if inputs.is_empty() {
        return Err(Error::invalid("merge", "no input CSVs"));
    }
    // the merged CSV and its sidecar overwrite no input, nor an input's sidecar or record
    let mut ins: Vec<(PathBuf, String)> = Vec::new();
    for p in inputs {
        ins.push((file_key(p), format!("the input {}", p.display())));
        for (q, what) in [(timing_path(p), "timing sidecar"), (spec_record(p), "spec record")] {
            ins.push((file_key(&q), format!("the {what} of the input {}", p.display())));
        }
    }
    for (o, what) in [(out.to_path_buf(), "--out"), (timing_path(out), "its timing sidecar")] {
        let k = file_key(&o);
        if let Some((_, w)) = ins.iter().find(|(q, _)| *q == k) {
            let whose = if what == "--out" { String::new() } else { format!(" ({what} {})", o.display()) };
            return Err(Error::invalid(
                "--out",
                format!("`{}`{whose} is {w}: merging would overwrite it; give another --out", out.display()),
            ));
        }
    }
    let expect = match expect {
        Some(e) => Some(e),
        None => expect_from_records(inputs)?,
    };
    let mut head: Option<String> = None;
    let mut all: BTreeMap<u64, String> = BTreeMap::new();
    for p in inputs {
        let (h, rows) = read_input(p)?;
        match &head {
            None => head = Some(h),
            Some(h0) if *h0 != h => {
                return Err(Error::invalid(&p.display().to_string(), "header differs from the first input's"));
            }
            _ => {}
        }
        for (k, v) in rows {
            if let Some(old) = all.insert(k, v.clone()) {
                if old != v {
                    return Err(Error::invalid(
                        &p.display().to_string(),
                        format!("point {k} also in another input with different values"),
                    ));
                }
            }
        }
    }
    let n = all.len() as u64;
    let last = all.keys().next_back().copied().unwrap_or(0);
    match expect {
        Some(e) if n != e || (n > 0 && last != e - 1) => {
            let missing: Vec<String> =
                (0..e).filter(|k| !all.contains_key(k)).take(10).map(|k| k.to_string()).collect();
            return Err(Error::invalid(
                "merge",
                format!("{n} of {e} points present; missing e.g. {}", missing.join(" ")),
            ));
        }
        None if n > 0 && last + 1 != n => {
            return Err(Error::invalid(
                "merge",
                format!("indices 0..={last} have gaps ({n} rows): a shard is missing"),
            ));
        }
        _ => {}
    }
    // timing sidecars, read before anything is written
    let sides: Vec<PathBuf> = inputs.iter().map(|p| timing_path(p)).collect();
    let mut times = None;
    if sides.iter().all(|s| s.exists()) {
        let mut th = None;
        let mut trows = BTreeMap::new();
        for s in &sides {
            let (h, rows) = read_csv(s)?;
            th.get_or_insert(h);
            trows.extend(rows);
        }
        times = Some(table_text(th.as_deref().unwrap_or("index"), trows.values()));
    }
    let stream = crate::output::check_target("--out", out)? == crate::output::Target::Stream;
    if !stream {
        // the merged CSV and its sidecar are written through temporaries beside them
        let mut files = vec![crate::output::final_tmp_path(out)];
        if times.is_some() {
            files.push(crate::output::final_tmp_path(&timing_path(out)));
        }
        crate::output::check_writable("--out", out.parent().unwrap_or(Path::new("")), &files)?;
    }
    let text = table_text(head.as_deref().unwrap_or("index"), all.values());
    if !stream {
        if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
        }
    }
    write_table(out, &text)?;
    // the sidecar sits beside a file (beside the link where `out` is one); a stream has no
    // "beside" (`/proc/self/fd/1.timing.csv`), so its wall times are left in the shards' sidecars
    let mut timing = None;
    let timing_dropped = stream && times.is_some();
    if let (false, Some(t)) = (stream, times) {
        let tp = timing_path(out);
        write_table(&tp, &t).inspect_err(|_| crate::output::discard(out))?;
        timing = Some(tp);
    }
    Ok(MergeSummary { rows: n, timing, streamed: stream.then_some(text), timing_dropped })
}
