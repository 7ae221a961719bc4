// `!(a < b)` is used on purpose: it is true for NaN, which these guards must reject or stop on.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// A line on stderr; a closed or full stderr loses the line instead of panicking as `eprintln!` does.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

mod cli;

/// Grains in a vertically vibrated shallow box: exact single-grain bounce maps.
#[derive(Parser)]
#[command(name = "shallowbox", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Impact sequence of one grain (CSV: n,t,phase,wall,z,v_in,v_out,wall_v).
    Orbit(cli::orbit::OrbitArgs),
    /// Steady states (attractors) at one parameter point, from several initial conditions.
    Classify(cli::classify::ClassifyArgs),
    /// Regime map over two parameters (CSV + PNG), in parallel, resumable.
    Map(cli::map::MapArgs),
    /// Post-impact velocities against one parameter, several curves overlaid (CSV + PNG).
    Bifurcation(cli::bifurcation::BifurcationArgs),
    /// Follow a periodic orbit in one parameter: bifurcations and non-smooth ends located (CSV + PNG).
    Continue(cli::continuation::ContinueArgs),
    /// Grain height z(t) and the walls over a few periods, one panel per case (CSV + PNG).
    Trace(cli::trace::TraceArgs),
    /// Relative difference of steady bounce velocities against a reference curve (CSV, PNG, text).
    Validate(cli::validate::ValidateArgs),
    /// Many-grain event-driven MD of a scene file (progress bar, checkpoints, --resume).
    Edmd(cli::edmd::EdmdArgs),
    /// EDMD contrast sweep over scene parameters (CSV + PNG), in parallel, resumable, shardable.
    Sweep(cli::sweep::SweepArgs),
    /// Join shard CSVs of a sweep into the CSV an unsharded run writes.
    Merge(cli::merge::MergeArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => {
            // --help, --version
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            return ExitCode::from(2);
        }
        Err(e) => {
            // one line, as for every other bad input (clap adds usage and a --help hint)
            let text = e.render().to_string();
            let mut lines = text.lines().skip_while(|l| l.trim().is_empty());
            let mut first = lines.next().unwrap_or("error: bad arguments").trim_end().to_string();
            if first.ends_with(':') {
                // a list that follows on indented lines (the missing required arguments)
                let items: Vec<&str> =
                    lines.take_while(|l| l.starts_with(' ') && !l.trim().is_empty()).map(str::trim).collect();
                first = format!("{first} {}", items.join(", "));
            }
            say!("{} (see --help)", first.trim_end());
            return ExitCode::from(2);
        }
    };
    let r = match &cli.cmd {
        Cmd::Orbit(a) => cli::orbit::run(a),
        Cmd::Classify(a) => cli::classify::run(a),
        Cmd::Map(a) => cli::map::run(a),
        Cmd::Bifurcation(a) => cli::bifurcation::run(a),
        Cmd::Continue(a) => cli::continuation::run(a),
        Cmd::Trace(a) => cli::trace::run(a),
        Cmd::Validate(a) => cli::validate::run(a),
        Cmd::Edmd(a) => cli::edmd::run(a),
        Cmd::Sweep(a) => cli::sweep::run(a),
        Cmd::Merge(a) => cli::merge::run(a),
    };
    match r {
        Ok(()) | Err(shallowbox::Error::Closed) => ExitCode::SUCCESS,
        Err(e) => {
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "error: {e}");
            ExitCode::from(2)
        }
    }
}
