//! Property tests over the flag parser and the spec loaders: random values (NaN, ±inf, ±1e±300,
//! 0, empty arrays, wrong types, unknown keys) never panic, never run past a time bound and never
//! write a non-finite number. Fixed seeds and modest case counts, so the suite stays fast and a
//! failure reproduces.
mod support;

use proptest::prelude::*;
use shallowbox::edmd::Scene;
use shallowbox::map::raster::MapSpec;
use std::path::Path;
use std::time::{Duration, Instant};
use support::{run_bounded, Tmp};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const SEED: u64 = 20_261_214;

/// Numbers users should not give, and some they may.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e300".to_string()),
        Just("-1e300".to_string()),
        Just("1e-300".to_string()),
        Just("-1e-300".to_string()),
        Just("0".to_string()),
        Just("-0".to_string()),
        Just("1".to_string()),
        (-1e4f64..1e4).prop_map(|x| format!("{x}")),
        (-30i32..30).prop_map(|e| format!("1e{e}")),
        (0.0f64..1.0).prop_map(|x| format!("{x}")),
    ]
}

/// A TOML right-hand side: numbers above, plus wrong types and empty or odd arrays.
fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => number(),
        1 => Just("[]".to_string()),
        1 => Just("\"x\"".to_string()),
        1 => Just("\"\"".to_string()),
        1 => Just("true".to_string()),
        1 => Just("[nan, 1.0, 2.0]".to_string()),
        1 => Just("{ a = 1 }".to_string()),
        1 => (0u64..u64::MAX).prop_map(|n| n.to_string()),
    ]
}

/// Replace the value of the `k`-th `key = value` line of `text` (or add an unknown key).
fn mutate(text: &str, k: usize, v: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let keyed: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            let l = lines[i].trim_start();
            !l.starts_with('#') && !l.starts_with('[') && l.contains(" = ")
        })
        .collect();
    if k >= keyed.len() {
        return format!("{text}\nunknown_key = {v}\n");
    }
    let i = keyed[k % keyed.len()];
    let key = lines[i].split(" = ").next().unwrap();
    let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    out[i] = format!("{key} = {v}");
    out.join("\n") + "\n"
}

fn assert_clean(args: &[&str], o: &std::process::Output, files: &[&Path]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "`{}` panicked: {err}", args.join(" "));
    match o.status.code() {
        Some(0) => {
            let out = String::from_utf8_lossy(&o.stdout);
            assert!(finite_text(&out), "`{}` printed a non-finite number", args.join(" "));
            for f in files {
                if let Ok(t) = std::fs::read_to_string(f) {
                    assert!(finite_text(&t), "`{}` wrote a non-finite number to {}", args.join(" "), f.display());
                }
            }
        }
        Some(2) => assert!(
            err.starts_with("error: ") && err.trim_end().lines().filter(|l| l.starts_with("error")).count() == 1,
            "`{}`: {err}",
            args.join(" ")
        ),
        c => panic!("`{}` exited with {c:?}: {err}", args.join(" ")),
    }
}

fn finite_text(t: &str) -> bool {
    !t.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|w| matches!(w, "nan" | "NaN" | "inf" | "Infinity"))
}

const FLAGS: [&str; 11] =
    ["--amp", "--omega", "--gamma", "--zeta", "--beta", "--rn", "--height", "--gravity", "--v0-wall", "--z0", "--v0"];

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(SEED), .. ProptestConfig::default() })]

    #[test]
    fn orbit_and_classify_flags_never_panic_hang_or_print_non_finite(
        profile in prop_oneof![Just("sine"), Just("parabolic"), Just("sawtooth")],
        classify in any::<bool>(),
        picks in proptest::collection::vec((0usize..FLAGS.len(), number()), 0..5),
    ) {
        let t = Tmp::new("flags");
        let mut args: Vec<String> = vec![if classify { "classify" } else { "orbit" }.into(), "--profile".into(), profile.into()];
        if classify {
            args.extend(["--ics".to_string(), "2".to_string()]);
        }
        for (f, v) in &picks {
            if classify && (FLAGS[*f] == "--z0" || FLAGS[*f] == "--v0") {
                continue;
            }
            args.push(FLAGS[*f].to_string());
            args.push(v.clone());
        }
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let o = run_bounded(&t.0, &a, Duration::from_secs(20));
        assert_clean(&a, &o, &[]);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(SEED), .. ProptestConfig::default() })]

    #[test]
    fn map_spec_loader_never_panics_and_accepts_only_finite_ranges(k in 0usize..40, v in toml_value()) {
        let base = std::fs::read_to_string(format!("{ROOT}/maps/azeta_beta_panels.toml")).unwrap();
        let text = mutate(&base, k, &v);
        let t0 = Instant::now();
        if let Ok(spec) = toml::from_str::<MapSpec>(&text) {
            if spec.validate().is_ok() {
                for a in [spec.x, spec.y] {
                    prop_assert!(a.min.is_finite() && a.max.is_finite() && a.max > a.min);
                }
            }
        }
        prop_assert!(t0.elapsed() < Duration::from_secs(5));
    }

    #[test]
    fn scene_loader_never_panics_and_refuses_what_would_not_fit(k in 0usize..45, v in toml_value()) {
        let base = std::fs::read_to_string(format!("{ROOT}/maps/fig5_beta01.toml")).unwrap();
        let text = mutate(&base, k, &v);
        let t0 = Instant::now();
        if let Ok(sc) = Scene::from_toml(&text, "scene") {
            let s = sc.setup().unwrap();
            prop_assert!(s.amp.is_finite() && s.omega.is_finite() && s.gamma().is_finite());
            prop_assert!(sc.bx.lx * sc.bx.ly <= 4e9);
            prop_assert!(sc.grains.init_speed <= 1e3);
        }
        prop_assert!(t0.elapsed() < Duration::from_secs(5));
    }

    #[test]
    fn sweep_spec_loader_never_panics(k in 0usize..70, v in toml_value()) {
        let base = std::fs::read_to_string(format!("{ROOT}/maps/sweep_fig7_omega.toml")).unwrap();
        let text = mutate(&base, k, &v);
        let t0 = Instant::now();
        if let Ok(spec) = toml::from_str::<shallowbox::edmd::sweep::spec::SweepSpec>(&text) {
            if let Ok(r) = spec.resolve(false) {
                let _ = r.validate(&[0, r.total().saturating_sub(1)]);
            }
        }
        prop_assert!(t0.elapsed() < Duration::from_secs(10));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(SEED), .. ProptestConfig::default() })]

    /// The commands whose spec types live in the binary, run for real on mutated small specs.
    #[test]
    fn bifurcation_trace_validate_specs_run_cleanly_or_are_refused(
        which in 0usize..3, k in 0usize..30, v in toml_value(),
    ) {
        let (cmd, file) = [("bifurcation", "fig2_right.toml"), ("trace", "fig3_traces.toml"), ("validate", "validate_beta_half.toml")][which];
        let base = std::fs::read_to_string(format!("{ROOT}/maps/{file}"))
            .unwrap()
            .replace("n = 400", "n = 4")
            .replace("n = 190", "n = 4")
            .replace("ics = 12", "ics = 2")
            .replace("ics = 8", "ics = 2");
        let t = Tmp::new("cmd");
        let spec = t.spec(&mutate(&base, k, &v));
        let out = t.path("o");
        let args = [cmd, spec.to_str().unwrap(), "--out", out.to_str().unwrap()];
        let o = run_bounded(&t.0, &args, Duration::from_secs(30));
        let csv = t.path("o.csv");
        let txt = t.path("o.txt");
        assert_clean(&args, &o, &[&csv, &txt]);
        if o.status.code() == Some(2) {
            let left: Vec<_> = std::fs::read_dir(&t.0).unwrap().map(|e| e.unwrap().file_name()).collect();
            prop_assert_eq!(left.len(), 1, "a refused run left files: {:?}", left);
        }
    }
}
