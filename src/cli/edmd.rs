//! `shallowbox edmd SCENE.toml`: run a many-grain scene (EDMD) with progress, checkpoints and
//! exact resume.
use clap::Args;
use shallowbox::edmd::run::{run_scene, RunOpts};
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
    // the scene is checked before anything is created next to the output
    shallowbox::edmd::Scene::load(&a.scene)?;
    // one run per output directory (DIR.lock next to it, removed at the end)
    let _lock = shallowbox::output::lock(&out)?;
    // never overwrite a run silently: continue it or start over, on request
    if !a.resume {
        if let Some(f) = ["checkpoint.bin", "summary.json"].iter().map(|f| out.join(f)).find(|f| f.exists()) {
            if a.fresh {
                // the checkpoint first: a kill in between leaves the old, finished run whole
                let _ = std::fs::remove_file(out.join("checkpoint.bin"));
                let _ = std::fs::remove_file(out.join("summary.json"));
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
    // end) has nothing to continue from; one with a checkpoint is decided by `run_scene`: left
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
    let s = run_scene(&a.scene, &RunOpts { out: out.clone(), resume: a.resume, progress: !a.quiet, stop_after: None })?;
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
