//! `shallowbox classify`: the attractors at one parameter point.
use super::args::DriveArgs;
use clap::Args;
use shallowbox::error::{Error, Result};
use shallowbox::map::classify::{classify_point, Attractor, ClassifyParams, LyapunovStatus};
use shallowbox::map::jacobian::REGENERATIVE_MIN_BLOCKS;
use shallowbox::with_solver;
use std::fmt::Write as _;

#[derive(Debug, Clone, Args)]
pub struct ClassifyArgs {
    #[command(flatten)]
    pub drive: DriveArgs,
    /// Number of seeded initial conditions.
    #[arg(long, default_value_t = 8, allow_hyphen_values = true)]
    pub ics: u64,
    /// Seed of the initial conditions.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Impacts at which a chaotic run stops refining λ₁ if its standard error is still above 1%
    /// of |λ₁|.
    #[arg(long, default_value_t = 10_000_000, allow_hyphen_values = true)]
    pub lyapunov_impacts: u64,
    /// Impacts a chaotic run goes on after its verdict, looking for a cycle (long transients).
    #[arg(long, default_value_t = CONFIRM, allow_hyphen_values = true)]
    pub confirm: u64,
}

/// Default chaotic confirmation of `classify`, in impacts (README, map convergence).
pub const CONFIRM: u64 = 16_000;

/// Standard error of λ₁ aimed at for a chaotic attractor, relative to |λ₁|.
pub const LYAPUNOV_REL_SE: f64 = 0.01;

#[derive(serde::Serialize)]
struct Report<'a> {
    profile: &'a str,
    amp: f64,
    omega: f64,
    gamma: f64,
    zeta: f64,
    beta: Option<f64>,
    rn: f64,
    height: f64,
    gravity: f64,
    ics: u64,
    seed: u64,
    lyapunov_rel_se_target: f64,
    lyapunov_impacts_budget: u64,
    confirm: u64,
    attractors: &'a [Attractor],
}

pub fn run(a: &ClassifyArgs) -> Result<()> {
    let setup = a.drive.setup()?;
    if a.ics == 0 || a.ics > 10_000 {
        return Err(Error::range("--ics", a.ics, "[1, 10000]"));
    }
    if a.confirm > 100_000_000 {
        return Err(Error::range("--confirm", a.confirm, "[0, 1e8]"));
    }
    if !(1000..=shallowbox::map::raster::MAX_LYAP_IMPACTS).contains(&a.lyapunov_impacts) {
        return Err(Error::range("--lyapunov-impacts", a.lyapunov_impacts, "[1000, 1e9]"));
    }
    let p = ClassifyParams {
        lyap_rel_se: LYAPUNOV_REL_SE,
        lyap_impacts: a.lyapunov_impacts,
        confirm: a.confirm,
        ..Default::default()
    };
    let att = with_solver!(&setup.solver(), s => classify_point(s, setup.rn, a.ics, a.seed, &p));
    if a.json {
        let r = Report {
            profile: setup.profile.name(),
            amp: setup.amp,
            omega: setup.omega,
            gamma: setup.gamma(),
            zeta: setup.zeta(),
            beta: (setup.profile == shallowbox::units::Profile::Parabolic).then_some(setup.beta),
            rn: setup.rn,
            height: setup.height,
            gravity: setup.gravity,
            ics: a.ics,
            seed: a.seed,
            lyapunov_rel_se_target: LYAPUNOV_REL_SE,
            lyapunov_impacts_budget: a.lyapunov_impacts,
            confirm: a.confirm,
            attractors: &att,
        };
        let text = serde_json::to_string_pretty(&r).map_err(|e| Error::io("stdout", e))?;
        return shallowbox::output::print(&format!("{text}\n"));
    }
    let mut out = String::new();
    let sawtooth = setup.profile == shallowbox::units::Profile::Sawtooth;
    if sawtooth {
        // no amplitude or frequency: the walls stand at ±h/2 and kick at V₀
        let _ = writeln!(
            out,
            "sawtooth V₀ = {}, g = {}, r_n = {}, h = {} σ: {} attractor(s) from {} initial conditions",
            setup.v0_wall,
            setup.gravity,
            setup.rn,
            setup.height,
            att.len(),
            a.ics
        );
    } else {
        let _ = writeln!(
            out,
            "{} A = {} σ, ω = {} √(g/σ), Γ = {:.4}, ζ = {:.4}{}, r_n = {}, h = {} σ: {} attractor(s) from {} initial conditions",
            setup.profile.name(),
            setup.amp,
            setup.omega,
            setup.gamma(),
            setup.zeta(),
            if setup.profile == shallowbox::units::Profile::Parabolic {
                format!(", β = {}", setup.beta)
            } else {
                String::new()
            },
            setup.rn,
            setup.height,
            att.len(),
            a.ics
        );
    }
    // exponents per box period, or per unit of time for the sawtooth, which has no period
    let unit = if sawtooth { "(1/t)" } else { "(1/T)" };
    let _ = writeln!(
        out,
        "{:<11} {:>6} {:>7} {:>6} {:>20} {:>20} {:>22}  {:<28} {:<28}",
        "regime",
        "basin",
        "period",
        "hits",
        format!("λ₁ ± SE {unit}"),
        format!("λ₂ ± SE {unit}"),
        "|μ| (multipliers)",
        "top v_out",
        "bottom v_out"
    );
    let pm = |l: Option<f64>, se: Option<f64>| match (l, se) {
        (Some(l), Some(se)) => format!("{l:.4} ± {se:.4}"),
        (Some(l), None) => format!("{l:.4} ± ?"),
        _ => "-".to_string(),
    };
    let list = |v: &[f64]| {
        if v.is_empty() {
            "-".to_string()
        } else {
            v.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(" ")
        }
    };
    for at in &att {
        let mu = if at.multipliers.is_empty() {
            "-".to_string()
        } else {
            at.multipliers
                .iter()
                .map(|(re, im)| format!("{:.4}", (re * re + im * im).sqrt()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            out,
            "{:<11} {:>6.3} {:>7} {:>6} {:>20} {:>20} {:>22}  {:<28} {:<28}",
            at.regime.name(),
            at.basin_fraction,
            at.period.map_or("-".into(), |p| format!("{p}T")),
            at.impacts_per_cycle.map_or("-".into(), |m| m.to_string()),
            pm(at.lyap.lyapunov, at.lyap.lyapunov_se),
            pm(at.lyap.lyapunov2, at.lyap.lyapunov2_se),
            mu,
            list(&at.top_v_out),
            list(&at.bottom_v_out)
        );
    }
    for at in &att {
        let l = &at.lyap;
        let how = match l.lyapunov_status {
            LyapunovStatus::Cycle => continue,
            LyapunovStatus::Converged => "to the target standard error",
            LyapunovStatus::BudgetReached => {
                "stopped at the --lyapunov-impacts budget, above the target standard error"
            }
            LyapunovStatus::ShortRun => "classification run only",
            LyapunovStatus::Undefined => continue,
        };
        let _ = writeln!(
            out,
            "{}: exponents from {} impacts{} ({how}); λ₁ + λ₂ − 2 ln r_n × impacts per period = {}",
            at.regime.name(),
            l.lyapunov_impacts.unwrap_or(0),
            l.lyapunov_stretches.map_or(String::new(), |k| {
                let few = if l.lyapunov_se.is_none() {
                    format!(", too few for a standard error (from {REGENERATIVE_MIN_BLOCKS})")
                } else {
                    String::new()
                };
                format!(" in {k} stretches between stickings{few}")
            }),
            l.sum_rule_residual.map_or("-".into(), |x| format!("{x:.2e}"))
        );
    }
    if sawtooth {
        let _ = writeln!(
            out,
            "sawtooth: no box period; a cycle is named by its impacts (hits), and exponents are per unit of time t"
        );
    }
    shallowbox::output::print(&out)
}
