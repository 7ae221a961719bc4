//! `shallowbox orbit` through the real binary: a good run (CSV shape, --skip, --out), every
//! kind of bad input (non-zero exit, one stderr line naming the flag, no panic, no rows), and a
//! sticking run that ends with a note.
mod common;

use common::Drive;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");
const HEADER: &str = "n,t,phase,wall,z,v_in,v_out,wall_v";

fn orbit(args: &[&str]) -> Output {
    Command::new(BIN).arg("orbit").args(args).output().expect("run shallowbox")
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).expect("utf-8 output")
}

/// One CSV row of an impact.
#[derive(Debug)]
struct Row {
    n: u64,
    t: f64,
    phase: f64,
    wall: String,
    z: f64,
    v_in: f64,
    v_out: f64,
    wall_v: f64,
}

fn parse(csv: &str) -> Vec<Row> {
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(HEADER), "header");
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 8, "row {l:?}");
            let num = |i: usize| -> f64 {
                let x: f64 = f[i].parse().unwrap_or_else(|_| panic!("field {i} of {l:?}"));
                assert!(x.is_finite(), "non-finite field {i} in {l:?}");
                x
            };
            Row {
                n: f[0].parse().unwrap_or_else(|_| panic!("n of {l:?}")),
                t: num(1),
                phase: num(2),
                wall: f[3].to_string(),
                z: num(4),
                v_in: num(5),
                v_out: num(6),
                wall_v: num(7),
            }
        })
        .collect()
}

const GOOD: [&str; 12] =
    ["--profile", "parabolic", "--beta", "0.3", "--amp", "0.1", "--omega", "8", "--rn", "0.8", "--impacts", "50"];

#[test]
fn good_run_writes_the_documented_csv() {
    let out = orbit(&GOOD);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "stderr: {}", text(&out.stderr));
    let csv = text(&out.stdout);
    let rows = parse(&csv);
    assert_eq!(rows.len(), 50);
    let (amp, omega, beta, h, rn) = (0.1, 8.0, 0.3, 1.82, 0.8);
    let drive = Drive::Parabolic { amp, omega, beta };
    let period = 2.0 * std::f64::consts::PI / omega;
    let d = 0.5 * (h - 1.0);
    let mut t_prev = 0.0;
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.n, i as u64 + 1, "{r:?}");
        assert!(r.t > t_prev, "time runs forward: {r:?}");
        t_prev = r.t;
        assert!((0.0..1.0).contains(&r.phase) && (r.t.fract() - r.phase).abs() < 1e-9, "{r:?}");
        // the wall's position and velocity at that phase (MODEL.md), the centre on it
        let (w, wv) = drive.wall(r.phase * period);
        let side = match r.wall.as_str() {
            "bottom" => -1.0,
            "top" => 1.0,
            other => panic!("wall {other:?}"),
        };
        assert!((r.z - (side * d + w)).abs() < 1e-9, "{r:?}");
        assert!((r.wall_v - wv).abs() < 1e-9, "{r:?}");
        // the impact rule in the lab frame: v′ = W − r(v − W), approaching before
        assert!((r.v_out - (r.wall_v - rn * (r.v_in - r.wall_v))).abs() < 1e-12 * (1.0 + r.v_in.abs()), "{r:?}");
        assert!((r.v_in - r.wall_v) * side > 0.0, "{r:?}");
    }

    // --skip N drops the first N impacts and keeps the numbering
    let mut args = GOOD.to_vec();
    args.extend(["--skip", "20"]);
    *args.iter_mut().rev().find(|a| **a == "50").unwrap() = "30";
    let out2 = orbit(&args);
    assert!(out2.status.success());
    let csv2 = text(&out2.stdout);
    let mut lines2 = csv2.lines();
    assert_eq!(lines2.next(), Some(HEADER));
    let tail: Vec<&str> = csv.lines().skip(1 + 20).collect();
    assert_eq!(lines2.collect::<Vec<_>>(), tail, "--skip 20 --impacts 30 = rows 21..50");

    // --out FILE writes the same CSV there, nothing on stdout, no partial file left
    let dir = std::env::temp_dir().join(format!("shallowbox-cli-orbit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("orbit.csv");
    let mut args = GOOD.to_vec();
    let fs = file.to_str().unwrap().to_string();
    args.extend(["--out", &fs]);
    let out3 = orbit(&args);
    assert!(out3.status.success(), "{}", text(&out3.stderr));
    assert!(out3.stdout.is_empty());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), csv);
    assert!(!dir.join("orbit.csv.partial").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn good_runs_of_every_profile_and_drive_form() {
    for args in [
        &["--profile", "sine", "--gamma", "3.0", "--omega", "8", "--impacts", "20"][..],
        &["--profile", "parabolic", "--zeta", "2.9", "--amp", "0.29", "--impacts", "20"],
        &[
            "--profile",
            "sine",
            "--gamma",
            "6.4",
            "--zeta",
            "0.8",
            "--height",
            "2.5",
            "--z0",
            "0.3",
            "--v0",
            "-1",
            "--impacts",
            "20",
        ],
        &["--profile", "sawtooth", "--gravity", "0", "--v0-wall", "1", "--v0", "0.5", "--rn", "0.9", "--impacts", "20"],
    ] {
        let out = orbit(args);
        assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
        let csv = text(&out.stdout);
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some(HEADER), "{args:?}");
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 20, "{args:?}");
        for r in rows {
            assert_eq!(r.split(',').count(), 8, "{args:?}: {r}");
            assert!(!r.contains("NaN") && !r.contains("inf"), "{args:?}: {r}");
        }
    }
}

/// A bad input: non-zero exit, exactly one line on stderr that names `flag`, no panic, no rows.
fn rejects(args: &[&str], flag: &str) {
    let t0 = Instant::now();
    let out = orbit(args);
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{args:?} was accepted");
    assert_ne!(out.status.code(), Some(101), "{args:?} panicked: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: stderr should be one line, got {err:?}");
    assert!(lines[0].contains(flag), "{args:?}: {:?} does not name {flag}", lines[0]);
    assert!(text(&out.stdout).lines().count() <= 1, "{args:?} wrote rows");
    assert!(t0.elapsed() < Duration::from_secs(10));
}

const DRIVE: [&str; 4] = ["--amp", "0.1", "--omega", "8"];

fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
    base.iter().chain(extra).copied().collect()
}

#[test]
fn bad_beta() {
    for b in ["0", "1", "1.5", "nan"] {
        rejects(&with(&DRIVE, &["--profile", "parabolic", "--beta", b]), "--beta");
    }
    // β belongs to the parabolic profile only
    rejects(&with(&DRIVE, &["--profile", "sine", "--beta", "0.3"]), "--beta");
}

#[test]
fn bad_height() {
    for h in ["1", "0.5", "inf", "nan"] {
        rejects(&with(&DRIVE, &["--height", h]), "--height");
    }
}

#[test]
fn bad_amplitude_frequency_restitution_gravity() {
    rejects(&["--amp=-0.1", "--omega", "8"], "--amp");
    rejects(&["--amp", "0.1", "--omega", "0"], "--omega");
    rejects(&["--amp", "0.1", "--omega=-8"], "--omega");
    rejects(&with(&DRIVE, &["--rn", "1.2"]), "--rn");
    rejects(&with(&DRIVE, &["--rn=-0.1"]), "--rn");
    rejects(&with(&DRIVE, &["--gravity=-1"]), "--gravity");
}

/// Negative numbers written as a separate argument (`--amp -0.1`) must reach the range check
/// too, not be taken for an unknown short flag.
#[test]
fn bad_negative_values_as_separate_arguments() {
    rejects(&["--amp", "-0.1", "--omega", "8"], "--amp");
    rejects(&with(&DRIVE, &["--rn", "-0.1"]), "--rn");
    rejects(&with(&DRIVE, &["--gravity", "-1"]), "--gravity");
}

#[test]
fn drive_needs_exactly_two_of_amp_omega_gamma_zeta() {
    for args in [
        &["--amp", "0.1", "--omega", "8", "--gamma", "6.4"][..],
        &["--amp", "0.1", "--omega", "8", "--gamma", "6.4", "--zeta", "0.8"],
        &["--amp", "0.1"],
        &["--gamma", "3"],
        &[],
    ] {
        let out = orbit(args);
        let err = text(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        for f in ["--amp", "--omega", "--gamma", "--zeta"] {
            assert!(err.contains(f), "{args:?}: {err} does not name {f}");
        }
        rejects(args, "--amp");
    }
}

#[test]
fn non_finite_numbers() {
    rejects(&["--amp", "nan", "--omega", "8"], "--amp");
    rejects(&["--amp", "NaN", "--omega", "8"], "--amp");
    rejects(&["--amp", "0.1", "--omega", "inf"], "--omega");
    rejects(&["--gamma", "nan", "--omega", "8"], "--gamma");
    rejects(&["--zeta", "inf", "--omega", "8"], "--zeta");
    rejects(&with(&DRIVE, &["--rn", "nan"]), "--rn");
    rejects(&with(&DRIVE, &["--gravity", "inf"]), "--gravity");
    rejects(&with(&DRIVE, &["--z0", "nan"]), "--z0");
    rejects(&with(&DRIVE, &["--v0", "inf"]), "--v0");
    rejects(&["--profile", "sawtooth", "--v0-wall", "nan"], "--v0-wall");
}

#[test]
fn zero_impacts() {
    rejects(&with(&DRIVE, &["--impacts", "0"]), "--impacts");
}

#[test]
fn start_outside_the_box() {
    // h = 1.82: --z0 is measured from the box's mid-plane at t = 0, so the centre fits in
    // [−(h−1)/2, (h−1)/2] = [−0.41, 0.41]
    for z in ["0.42", "-0.411", "5"] {
        let arg = format!("--z0={z}");
        rejects(&with(&DRIVE, &[&arg]), "--z0");
    }
}

/// Γ = 0.5: the grain settles on the bottom and rides it for good; the run ends early with a
/// stuck row and a note instead of chattering forever.
#[test]
fn sticking_run_ends_quickly_with_a_note() {
    let t0 = Instant::now();
    let out = orbit(&["--gamma", "0.5", "--omega", "8", "--impacts", "100000"]);
    let dt = t0.elapsed();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(dt < Duration::from_secs(5), "took {dt:?}");
    let err = text(&out.stderr);
    assert!(err.starts_with("note:") && err.lines().count() == 1, "stderr {err:?}");
    let csv = text(&out.stdout);
    let last = csv.lines().last().unwrap();
    assert!(last.contains("bottom_stuck_forever"), "last row {last}");
    assert!(csv.lines().count() < 10_000, "{} rows before sticking", csv.lines().count());
}
