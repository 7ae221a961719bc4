//! `shallowbox map SPEC.toml`: a regime map (CSV + PNG), parallel, resumable.
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use shallowbox::error::Result;
use shallowbox::map::raster::{run_map, MapSpec, Palette};
use shallowbox::spec_file::read_spec;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PaletteArg {
    Paper,
    Rich,
}

#[derive(Debug, Clone, Args)]
pub struct MapArgs {
    /// Map spec (TOML), see maps/*.toml.
    pub spec: PathBuf,
    /// Output prefix (PREFIX.csv, PREFIX.png); default: the spec's `out`, else next to the spec.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Colour scheme of the PNG (overrides the spec).
    #[arg(long, value_enum)]
    pub palette: Option<PaletteArg>,
    /// Worker threads (default: all cores). The output does not depend on it.
    #[arg(long, allow_hyphen_values = true)]
    pub threads: Option<usize>,
    /// Start over instead of resuming a killed run of the same spec.
    #[arg(long)]
    pub fresh: bool,
}

pub fn run(a: &MapArgs) -> Result<()> {
    let mut spec: MapSpec = read_spec(&a.spec)?;
    if let Some(p) = a.palette {
        spec.palette = Some(if p == PaletteArg::Rich { Palette::Rich } else { Palette::Paper });
    }
    spec.validate()?;
    let prefix = match (&a.out, &spec.out) {
        (Some(o), _) => o.clone(),
        (None, Some(o)) => PathBuf::from(o),
        (None, None) => a.spec.with_extension(""),
    };
    let outputs: Vec<PathBuf> =
        ["csv", "png", "curves.csv", "spec.toml"].iter().map(|e| shallowbox::output::with_ext(&prefix, e)).collect();
    shallowbox::output::check_apart("--out", &outputs, &[("the spec file", &a.spec)])?;
    let pool = super::thread_pool(a.threads)?;
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:40}] {pos}/{len} pixels, {per_sec}, ETA {eta}")
            .unwrap()
            .progress_chars("=> "),
    );
    bar.set_message(a.spec.display().to_string());
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let s = pool.install(|| run_map(&spec, &prefix, a.fresh, &progress))?;
    bar.finish_and_clear();
    let counts: Vec<String> =
        s.counts.iter().map(|(r, n)| format!("{} {:.1}%", r.name(), 100.0 * *n as f64 / s.pixels as f64)).collect();
    say!(
        "{} pixels{} in {:.1} s ({:.0} pixels/s): {}",
        s.pixels,
        if s.resumed_from > 0 { format!(" (resumed at {})", s.resumed_from) } else { String::new() },
        s.seconds,
        (s.pixels - s.resumed_from) as f64 / s.seconds.max(1e-9),
        counts.join(", ")
    );
    if s.curve_seconds > 0.0 {
        say!(
            "{} curve entr{} in {:.1} s",
            spec.curves.len(),
            if spec.curves.len() == 1 { "y" } else { "ies" },
            s.curve_seconds
        );
    }
    for n in &s.notes {
        say!("{n}");
    }
    match &s.curves_csv {
        Some(c) => say!("wrote {}, {} and {}", s.csv.display(), s.png.display(), c.display()),
        None => say!("wrote {} and {}", s.csv.display(), s.png.display()),
    }
    Ok(())
}
