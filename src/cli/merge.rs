//! `shallowbox merge A.csv B.csv ... --out FILE`: join shard CSVs of a sweep into the CSV an
//! unsharded run writes (byte for byte), and their timing sidecars.
use clap::Args;
use shallowbox::edmd::sweep::plot::{draw_all, draw_all_text};
use shallowbox::edmd::sweep::run::{check_outputs, check_shards, merge};
use shallowbox::edmd::sweep::spec::load;
use shallowbox::error::{Error, Result};
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// Shard CSVs (any order).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Merged CSV (a FIFO, device or `/dev/stdout` is written as a stream, with no timing
    /// sidecar).
    #[arg(long)]
    pub out: PathBuf,
    /// The sweep spec: check that every point is present, then draw its figures.
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// With --spec: its [full] variant.
    #[arg(long)]
    pub full: bool,
}

pub fn run(a: &MergeArgs) -> Result<()> {
    if a.full && a.spec.is_none() {
        return Err(Error::invalid(
            "--full",
            "picks the [full] variant of the spec given with --spec: give --spec SPEC",
        ));
    }
    let r = match &a.spec {
        Some(p) => Some(load(p)?.resolve(a.full)?),
        None => None,
    };
    shallowbox::output::check_target("--out", &a.out)?;
    if let (Some(r), Some(spec)) = (&r, &a.spec) {
        let mut keep: Vec<(&str, &std::path::Path)> = vec![("the spec file", spec)];
        keep.extend(a.inputs.iter().map(|p| ("an input shard", p.as_path())));
        check_outputs(r, &a.out, "--out", &keep)?;
        check_shards(r, &a.inputs)?;
    }
    let s = merge(&a.inputs, &a.out, r.as_ref().map(|r| r.total()))?;
    say!("{} points from {} files → {}", s.rows, a.inputs.len(), a.out.display());
    if let Some(t) = &s.timing {
        say!("timing → {}", t.display());
    }
    if s.timing_dropped {
        say!("no timing sidecar: --out is a stream (the wall times stay in the shards' .timing.csv)");
    }
    if let Some(r) = r {
        // a stream cannot be read back: the figures are drawn from the rows just written to it
        let figs = match &s.streamed {
            Some(text) => draw_all_text(&r, &a.out.display().to_string(), text)?,
            None => draw_all(&r, &a.out)?,
        };
        for f in figs {
            say!("wrote {}", f.display());
        }
    }
    Ok(())
}
