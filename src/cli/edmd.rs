//! `shallowbox edmd SCENE.toml`: run a many-grain scene (EDMD) with progress, checkpoints and
//! exact resume.
use clap::Args;
use shallowbox::edmd::run::{run_scene_text, RunOpts, RUN_FILES};
use shallowbox::error::Result;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct EdmdArgs {
    /// Scene file (TOML; see maps/fig5_*.toml).
    pub scene: PathBuf,
    /// Continue from OUT/checkpoint.bin (bit-for-bit the same run as an unbroken one).
    #[arg(long)]
    pub resume: bool,
    /// Output directory (default results/edmd/<scene name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Start over in an output directory that holds a run (without it such a directory is refused).
    #[arg(long, conflicts_with = "resume")]
    pub fresh: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: &EdmdArgs) -> Result<()> {
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = a.scene.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "scene".into());
        PathBuf::from("results/edmd").join(stem)
    });
    if out.as_os_str().is_empty() || out.exists() && !out.is_dir() {
        return Err(shallowbox::Error::invalid("--out", format!("`{}` is not a directory", out.display())));
    }
    // the scene is read once (a pipe can be read only once) and checked before anything is
    // created next to the output
    let text = shallowbox::output::read_spec_text(&a.scene)?;
    shallowbox::edmd::Scene::from_toml(&text, &a.scene.display().to_string())?;
    // the run's files (--fresh removes them) are never the scene itself
    let files: Vec<PathBuf> = RUN_FILES.iter().map(|f| out.join(f)).collect();
    shallowbox::output::check_apart("--out", &files, &[("the scene file", &a.scene)])?;
    shallowbox::output::check_writable("--out", &out, &[shallowbox::output::lock_path(&out)])?;
    // one run per output directory (DIR.lock next to it, removed at the end)
    let _lock = shallowbox::output::lock(&out)?;
    // never overwrite a run silently: continue it or start over, on request
    if !a.resume {
        if let Some(f) = ["checkpoint.bin", "summary.json"].iter().map(|f| out.join(f)).find(|f| f.exists()) {
            if a.fresh {
                remove_run(&out);
            } else {
                return Err(shallowbox::Error::invalid(
                    "--out",
                    format!(
                        "{} holds a run ({}); --resume continues it, --fresh starts over",
                        out.display(),
                        f.display()
                    ),
                ));
            }
        }
    }
    // a finished run written without a checkpoint (`run.checkpoint_every = 0` and none at its
    // end) has nothing to continue from; one with a checkpoint is decided by `run_scene_text`: left
    // as it is when at its last sample and the scene is unchanged (its summary holds the run's
    // own timings), extended by a longer run.periods, refused by name on any other change
    let finished =
        || say!("{} holds a finished run (summary.json): nothing to resume; --fresh starts over", out.display());
    if a.resume && out.join("summary.json").exists() && !out.join("checkpoint.bin").exists() {
        finished();
        return Ok(());
    }
    if a.resume && !out.join("checkpoint.bin").exists() {
        // a job script may resume whatever it finds; the user is told it found nothing
        say!("{}: no checkpoint to resume; the run starts from t = 0", out.display());
    }
    let opts = RunOpts { out: out.clone(), resume: a.resume, progress: !a.quiet, stop_after: None };
    let s = run_scene_text(&a.scene, &text, &opts)?;
    if s.untouched {
        finished();
        return Ok(());
    }
    say!(
        "{} samples, {} events ({:.2} M events/s this run), <c> = {:.4} over {} samples after warm-up; outputs in {}",
        s.samples,
        s.events,
        s.events_per_second / 1e6,
        s.mean_contrast,
        s.averaged_samples,
        out.display()
    );
    Ok(())
}

/// Remove the files a run writes into `out` (`--fresh`, in `RUN_FILES`' order), so that none of
/// an earlier, longer run is left beside the new one, top views and frames included. Other files
/// are left alone.
fn remove_run(out: &std::path::Path) {
    for f in RUN_FILES {
        let _ = std::fs::remove_file(out.join(f));
    }
    let numbered = |name: &str, head: &str, tail: &str| {
        name.strip_prefix(head)
            .and_then(|r| r.strip_suffix(tail))
            .is_some_and(|k| k.len() >= 6 && k.bytes().all(|b| b.is_ascii_digit()))
    };
    for (dir, head, tail) in [(out.to_path_buf(), "top_", ".png"), (out.join("xyz"), "frame_", ".xyz")] {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if numbered(&name, head, tail) && e.file_type().is_ok_and(|t| t.is_file()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}
