//! `shallowbox sweep SPEC.toml`: EDMD contrast sweeps in parallel, resumable, shardable.
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use shallowbox::edmd::sweep::plot::{draw_all, redraw_traces};
use shallowbox::edmd::sweep::run::{
    check_complete, check_csv_target, check_csv_writable, check_outputs, default_csv, parse_shard, run_sweep,
    shard_points, Progress, SweepOpts,
};
use shallowbox::edmd::sweep::spec::load;
use shallowbox::error::{Error, Result};
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// Sweep spec (TOML), see maps/sweep_*.toml.
    pub spec: PathBuf,
    /// Run only the points with index % N == K (cluster job arrays); join with `merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Worker threads (default: all cores); each point runs on one. The CSV does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output CSV (default: the spec's `out` + .csv, or + .shard-K-of-N.csv).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Discard a partial run of this output instead of resuming it.
    #[arg(long, conflicts_with = "plot_only")]
    pub fresh: bool,
    /// Use the spec's [full] variant (full resolution; output prefix `out`_full by default).
    #[arg(long)]
    pub full: bool,
    /// Only draw the spec's figures from an existing CSV (and traced points' contrast plots
    /// from their time-series CSVs).
    #[arg(long)]
    pub plot_only: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Check the whole spec (every point's scene and placement, the figures, the outputs) and
    /// exit: 0 when a run would start, 2 with the usual one-line error otherwise. For job
    /// scripts, before they submit.
    #[arg(long, conflicts_with = "plot_only")]
    pub check: bool,
    /// Print the path of the CSV this invocation writes (PREFIX.csv, or PREFIX.shard-K-of-N.csv
    /// with --shard; with --full the [full] variant's prefix) after the checks of --check, and exit.
    #[arg(long, conflicts_with = "plot_only")]
    pub print_out: bool,
    /// Print the scene of point P (TOML, its seed included) for `shallowbox edmd`, and exit.
    #[arg(long, value_name = "P", conflicts_with_all = ["check", "print_out", "plot_only", "fresh"])]
    pub scene_of: Option<u64>,
}

pub fn run(a: &SweepArgs) -> Result<()> {
    let spec = load(&a.spec)?;
    let r = spec.resolve(a.full)?;
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    if let Some((_, n)) = shard.filter(|s| s.1 > r.total()) {
        return Err(Error::range("--shard", format!("K/{n}"), &format!("N ≤ {} (the sweep's points)", r.total())));
    }
    if a.plot_only && shard.is_some() {
        return Err(Error::invalid("--plot-only", "draws the whole sweep's figures: merge the shards, then draw"));
    }
    if a.out.is_none() && r.out.trim().is_empty() {
        return Err(Error::invalid("out", "empty: give an output prefix (or --out)"));
    }
    let csv = a.out.clone().unwrap_or_else(|| default_csv(&r, shard));
    let csv_key = if a.out.is_some() { "--out" } else { "out" };
    check_csv_target(csv_key, &csv)?;
    check_outputs(&r, &csv, csv_key, &[("the spec file", &a.spec)])?;
    if let Some(p) = a.scene_of {
        if p >= r.total() {
            return Err(Error::range("--scene-of", p, &format!("[0, {}]", r.total() - 1)));
        }
        if let Some((k, n)) = shard.filter(|&(k, n)| p % n != k) {
            return Err(Error::invalid(
                "--scene-of",
                format!("point {p} is not in --shard {k}/{n} (its points have index % {n} == {k})"),
            ));
        }
        let pt = r.point(p)?;
        let text = toml::to_string(&pt.scene).map_err(|e| Error::invalid("--scene-of", e.to_string()))?;
        shallowbox::output::print(&format!(
            "# point {p} of {}: {}\n{text}\n",
            a.spec.display(),
            r.describe(&pt.values)
        ))?;
        return Ok(());
    }
    if a.check || a.print_out {
        r.validate(&shard_points(r.total(), shard))?;
        if a.check {
            check_csv_writable(csv_key, &csv)?;
        }
        for (k, f) in r.figures.iter().enumerate() {
            shallowbox::output::check_target(&format!("figure[{k}].file"), std::path::Path::new(&f.file))?;
        }
        if a.print_out {
            shallowbox::output::print(&format!("{}\n", csv.display()))?;
        } else {
            let n = shard_points(r.total(), shard).len();
            say!("{}: {n} point{}, writes {}", a.spec.display(), if n == 1 { "" } else { "s" }, csv.display());
        }
        return Ok(());
    }
    if a.plot_only {
        if r.figures.is_empty() && r.trace.is_none() {
            return Err(Error::invalid("--plot-only", "the spec has no [[figure]] and no [trace]: nothing to draw"));
        }
        let mut figs = vec![];
        if !r.figures.is_empty() {
            // the figures are drawn only from a CSV of exactly this spec's points
            check_complete(&r, &csv)?;
            figs = draw_all(&r, &csv)?;
        }
        let traces = redraw_traces(&r)?;
        if let (true, true, Some(t)) = (figs.is_empty(), traces.is_empty(), &r.trace) {
            return Err(Error::invalid(
                "trace.dir",
                format!("{}: no point_PPPP_timeseries.csv to draw from (run the sweep first)", t.dir),
            ));
        }
        for f in figs.into_iter().chain(traces) {
            say!("wrote {}", f.display());
        }
        return Ok(());
    }
    // (as the run checks it, but naming the key or flag the CSV came from)
    check_csv_writable(csv_key, &csv)?;
    let pool = super::thread_pool(a.threads)?;
    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new(0) };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg} [{bar:30}] {pos}/{len} points, {elapsed_precise} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let name = a.spec.display().to_string();
    bar.set_message(name.clone());
    let progress = |p: Progress| {
        bar.set_length(p.total);
        bar.set_position(p.done);
        if let Some((i, k, kt, ev)) = p.sample {
            if k % 16 == 0 || k == kt {
                bar.set_message(format!("{name} (point {i}: sample {k}/{kt}, {:.1} M events)", ev as f64 / 1e6));
            }
        }
    };
    let opts = SweepOpts { csv, shard, fresh: a.fresh, stop_after: None };
    let s = pool.install(|| run_sweep(&r, &opts, &progress))?;
    bar.finish_and_clear();
    if s.retraced > 0 {
        say!("traced {} points run earlier without the trace that trace.points now asks for", s.retraced);
    }
    if s.already_complete {
        say!("{} is complete (no partial run); use --fresh to run again", s.csv.display());
    } else {
        let cpu = if s.point_cpu_seconds > 0.0 { s.point_cpu_seconds } else { s.point_seconds };
        let per_point = cpu / s.ran.max(1) as f64;
        // rates only when the clock resolved the points' time (none ran, or too short to time)
        let rates = if s.ran > 0 && cpu >= 1e-3 {
            format!(
                ": {per_point:.2} CPU-s per point, {:.0} points/hour per core, {:.2} M events per CPU-second",
                3600.0 / per_point,
                s.events as f64 / cpu / 1e6
            )
        } else {
            String::new()
        };
        say!(
            "{} points{} in {:.1} s wall{rates}",
            s.ran,
            if s.resumed_from > 0 { format!(" (resumed with {} done)", s.resumed_from) } else { String::new() },
            s.seconds,
        );
        say!("wrote {} and {}", s.csv.display(), s.timing.display());
    }
    if shard.is_none() && s.finished {
        for f in draw_all(&r, &s.csv)? {
            say!("wrote {}", f.display());
        }
    }
    Ok(())
}
