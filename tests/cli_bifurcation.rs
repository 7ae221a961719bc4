//! `shallowbox bifurcation` and `shallowbox validate` through the real binary: CSV shape, the
//! exact no-gravity orbit of MODEL.md, same bytes for 1 and 2 threads, the validation report,
//! and bad specs rejected before any work with one line naming the key.
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

mod support;
use support::Tmp;

fn run(cmd: &str, spec: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(BIN).arg(cmd).arg(spec).arg("--out").arg(out).args(extra).output().expect("run shallowbox")
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

const SMALL: &str = r#"
ics = 3
seed = 7
transient = 300
record = 16
[axis]
param = "amp"
min = 0.05
max = 0.35
n = 6
[fixed]
omega = 8.0
[[curves]]
label = "sine"
fixed = { profile = "sine" }
[[curves]]
label = "parabolic b=0.5"
color = [0, 0, 255]
fixed = { profile = "parabolic", beta = 0.5 }
"#;

#[test]
fn csv_has_every_curve_value_and_wall() {
    let t = Tmp::new("shape");
    let out = run("bifurcation", &t.spec(SMALL), &t.path("b"), &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(t.path("b.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("curve,amp,ic,wall,v_out,count"));
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    assert!(rows.iter().all(|r| r.len() == 6));
    for curve in ["sine", "parabolic b=0.5"] {
        for amp in ["0.075", "0.125", "0.325"] {
            for wall in ["top", "bottom"] {
                assert!(
                    rows.iter().any(|r| r[0] == curve && r[1] == amp && r[3] == wall),
                    "no {curve} {amp} {wall} row"
                );
            }
        }
    }
    // counts per (curve, value, ic) add up to the recorded impacts (nothing sticks here)
    let mut sum = std::collections::HashMap::new();
    for r in &rows {
        let v: f64 = r[4].parse().unwrap();
        assert!(v.is_finite());
        if r[3] == "top" {
            assert!(v < 0.0, "a grain leaves the top wall downwards: {r:?}");
        }
        *sum.entry((r[0].clone(), r[1].clone(), r[2].clone())).or_insert(0u64) += r[5].parse::<u64>().unwrap();
    }
    assert_eq!(sum.len(), 2 * 6 * 3);
    assert!(sum.values().all(|&c| c == 16), "{sum:?}");
    assert!(std::fs::metadata(t.path("b.png")).unwrap().len() > 10_000);
}

#[test]
fn no_gravity_orbit_is_the_exact_one() {
    // MODEL.md: r_n = 0.8, ω = 8, h = 1.8, g = 0, A = 0.0564σ: u ≈ 2.27511 at both walls
    let t = Tmp::new("exact");
    let spec = r#"
ics = 4
transient = 2000
record = 8
[axis]
param = "amp"
min = 0.0563
max = 0.0565
n = 1
[fixed]
omega = 8.0
height = 1.8
gravity = 0.0
rn = 0.8
[[curves]]
label = "sine"
fixed = { profile = "sine" }
"#;
    let out = run("bifurcation", &t.spec(spec), &t.path("e"), &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(t.path("e.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 8, "one value per wall and IC: {csv}");
    for r in rows {
        let f: Vec<&str> = r.split(',').collect();
        let v: f64 = f[4].parse().unwrap();
        let want = if f[3] == "top" { -2.27511 } else { 2.27511 };
        // MODEL.md quotes 6 digits
        assert!((v - want).abs() < 1e-5, "{r}");
        assert_eq!(f[5], "4", "period 1: each wall hit 4 times in 8 impacts: {r}");
    }
}

#[test]
fn same_bytes_for_one_and_two_threads() {
    let t = Tmp::new("threads");
    let spec = t.spec(SMALL);
    let a = run("bifurcation", &spec, &t.path("one"), &["--threads", "1"]);
    let b = run("bifurcation", &spec, &t.path("two"), &["--threads", "2"]);
    assert!(a.status.success() && b.status.success());
    assert_eq!(std::fs::read(t.path("one.csv")).unwrap(), std::fs::read(t.path("two.csv")).unwrap());
    let a = run("validate", &spec, &t.path("v1"), &["--threads", "1"]);
    let b = run("validate", &spec, &t.path("v2"), &["--threads", "2"]);
    assert!(a.status.success() && b.status.success());
    assert_eq!(std::fs::read(t.path("v1.csv")).unwrap(), std::fs::read(t.path("v2.csv")).unwrap());
}

#[test]
fn validate_reports_the_threshold_crossings() {
    // β = ½ against the sine at A = 0.1 … 0.3: the difference passes 1% and 5% inside the range
    let t = Tmp::new("validate");
    let spec = r#"
ics = 4
thresholds = [0.01, 0.05]
[axis]
param = "amp"
min = 0.09
max = 0.31
n = 11
[fixed]
omega = 8.0
rn = 0.8
height = 1.82
[[curves]]
label = "sine"
fixed = { profile = "sine" }
[[curves]]
label = "beta half"
fixed = { profile = "parabolic", beta = 0.5 }
"#;
    let out = run("validate", &t.spec(spec), &t.path("v"), &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let report = text(&out.stdout);
    assert_eq!(report, std::fs::read_to_string(t.path("v.txt")).unwrap());
    let crossing = |pct: &str| -> f64 {
        let line = report.lines().find(|l| l.contains(&format!("> {pct}%"))).unwrap_or_else(|| panic!("{report}"));
        line.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let (c1, c5) = (crossing("1"), crossing("5"));
    // measured: 0.45% at A = 0.1, ~20% at A = 0.3; crossings at A ≈ 0.17 and ≈ 0.25
    assert!((0.15..=0.2).contains(&c1) && (0.22..=0.28).contains(&c5) && c1 < c5, "{report}");
    let csv = std::fs::read_to_string(t.path("v.csv")).unwrap();
    assert_eq!(csv.lines().count(), 12);
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first[2], "both_T");
    let d: f64 = first[9].parse().unwrap();
    assert!(d > 1e-4 && d < 0.01, "A = 0.1: {d}");
    assert!(t.path("v.png").exists());
}

/// A bad spec: exit code 2, one stderr line naming `key`, no output written.
fn rejected(name: &str, spec: &str, key: &str) {
    for cmd in ["bifurcation", "validate"] {
        let t = Tmp::new(&format!("bad-{name}-{cmd}"));
        let start = std::time::Instant::now();
        let out = run(cmd, &t.spec(spec), &t.path("x"), &[]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: one line: {err}");
        assert!(err.starts_with("error: ") && err.contains(key), "{name}: names {key}: {err}");
        assert!(!err.contains("panicked"));
        assert!(!t.path("x.csv").exists() && !t.path("x.png").exists(), "{name}: no output");
        assert!(start.elapsed().as_secs_f64() < 2.0, "{name}: rejected before any work");
    }
}

fn replace(from: &str, to: &str) -> String {
    assert!(SMALL.contains(from), "{from}");
    SMALL.replacen(from, to, 1)
}

#[test]
fn unknown_keys_are_named() {
    rejected("top", &replace("record = 16", "recrod = 16"), "recrod");
    rejected("axis", &replace("n = 6", "n = 6\nstep = 0.1"), "step");
    rejected("curve", &replace("label = \"sine\"", "label = \"sine\"\ncolour = [1, 2, 3]"), "colour");
    rejected("curve-fixed", &replace("beta = 0.5 }", "bata = 0.5 }"), "bata");
    rejected("fixed", &replace("omega = 8.0", "omega = 8.0\nheigth = 1.8"), "heigth");
    rejected("param", &replace("param = \"amp\"", "param = \"amplitude\""), "amplitude");
}

#[test]
fn axis_without_a_range_is_rejected() {
    rejected("empty", &replace("max = 0.35", "max = 0.05"), "axis.max");
    rejected("reversed", &replace("max = 0.35", "max = 0.01"), "axis.max");
    rejected("no-n", &replace("n = 6", "n = 0"), "axis.n");
    rejected("missing-max", &replace("max = 0.35\n", ""), "max");
    rejected("no-axis", &SMALL.replace("[axis]\nparam = \"amp\"\nmin = 0.05\nmax = 0.35\nn = 6\n", ""), "axis");
}

#[test]
fn ranges_outside_the_domain_are_rejected() {
    rejected("negative-amp", &replace("min = 0.05", "min = -0.1"), "amp");
    rejected("rn", &replace("omega = 8.0", "omega = 8.0\nrn = 1.5"), "rn");
    rejected("swept-and-fixed", &replace("omega = 8.0", "omega = 8.0\namp = 0.1"), "amp");
    let beta = replace("param = \"amp\"\nmin = 0.05\nmax = 0.35", "param = \"beta\"\nmin = 0.5\nmax = 1.2")
        .replace("omega = 8.0", "omega = 8.0\namp = 0.3");
    rejected("beta", &beta, "beta");
    rejected("no-curves", &SMALL[..SMALL.find("[[curves]]").unwrap()], "curves");
    rejected("ics", &replace("ics = 3", "ics = 0"), "ics");
}
