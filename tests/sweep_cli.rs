//! `shallowbox sweep` / `merge` through the real binary: bad specs are rejected before any run
//! (one line naming the key, exit 2, no output written), a sweep killed by a signal resumes to
//! the CSV of an unbroken run, shards merged by the CLI equal the unsharded CSV.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sb-sweep-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec(periods: f64, axes: &str) -> String {
    format!(
        r#"
title = "cli test"
out = "out/t"
seed = 3
blocks = 4

[scene]
box = {{ lx = 12.0, ly = 4.65, height = 1.8 }}
drive = {{ profile = "parabolic", beta = 0.5, omega = 3.0, amp = 0.29 }}
grains = {{ n = 40 }}
grain_grain = {{ rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }}
grain_wall = {{ rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }}
run = {{ periods = {periods}, warmup = 2.0, samples_per_period = 1, snapshot_every = 0, xyz_every = 0, checkpoint_every = 0, strip_width = 1.0, tc = 1e-5, chatter_window = 1e-9 }}
{axes}
"#
    )
}

const AXES: &str = r#"
[[axis]]
key = "drive.beta"
values = [0.2, 0.4, 0.6, 0.8]
[[axis]]
key = "grains.n"
values = [30, 50]
"#;

fn sweep(d: &Path, spec_text: &str, extra: &[&str]) -> Output {
    let p = d.join("spec.toml");
    std::fs::write(&p, spec_text).unwrap();
    Command::new(BIN).current_dir(d).arg("sweep").arg(&p).arg("--quiet").args(extra).output().unwrap()
}

fn bad(name: &str, spec_text: &str, needles: &[&str]) {
    let d = dir(name);
    let o = sweep(&d, spec_text, &[]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{name}: not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: `{n}` not in: {err}");
    }
    assert!(!d.join("out").exists(), "{name}: output written before the error");
}

#[test]
fn bad_specs_are_rejected_before_any_run_naming_the_key() {
    bad("empty", &spec(4.0, "[[axis]]\nkey = \"drive.beta\"\nvalues = []\n"), &["axis[0].values", "empty"]);
    bad(
        "minmax",
        &spec(4.0, "[[axis]]\nkey = \"drive.beta\"\nmin = 0.8\nmax = 0.2\nn = 3\n"),
        &["axis[0].max", "empty range"],
    );
    bad("zero_n", &spec(4.0, "[[axis]]\nkey = \"drive.beta\"\nmin = 0.2\nmax = 0.8\nn = 0\n"), &["axis[0].n"]);
    bad("fit", &spec(4.0, "[[axis]]\nkey = \"grains.n\"\nvalues = [40, 5000]\n"), &["grains.n", "5000", "point 1"]);
    bad(
        "fit_fraction",
        &spec(4.0, "[[axis]]\nkey = \"grains.n_over_monolayer\"\nvalues = [0.5, 9.0]\n"),
        &["grains.n", "point 1"],
    );
    bad("unknown_axis_key", &spec(4.0, "[[axis]]\nkey = \"drive.bta\"\nvalues = [0.3]\n"), &["axis[0].key", "bta"]);
    bad("unknown_spec_key", &format!("colour = 1\n{}", spec(4.0, AXES)), &["colour"]);
    bad("unknown_scene_key", &spec(4.0, AXES).replace("grains = { n = 40 }", "grains = { n = 40, m = 1 }"), &["`m`"]);
    bad("beta_range", &spec(4.0, "[[axis]]\nkey = \"drive.beta\"\nvalues = [0.5, 1.5]\n"), &["drive.beta", "1.5"]);
    bad(
        "twice",
        &spec(4.0, "[[axis]]\nkey = \"drive.beta\"\nvalues = [0.5]\n[[axis]]\nkey = \"drive.beta\"\nvalues = [0.3]\n"),
        &["axis[1].key", "twice"],
    );
    bad("seed", &spec(4.0, "[[axis]]\nkey = \"grains.seed\"\nvalues = [1, 2]\n"), &["grains.seed"]);
    bad(
        "figure",
        &format!(
            "{}\n[[figure]]\nkind = \"heatmap\"\nfile = \"f.png\"\nx = \"drive.beta\"\ny = \"nope\"\n",
            spec(4.0, AXES)
        ),
        &["figure", "nope"],
    );
}

#[test]
fn sweep_killed_by_a_signal_resumes_to_the_unbroken_csv() {
    let d = dir("kill");
    let text = spec(60.0, AXES);
    let o = sweep(&d, &text, &["--threads", "1", "--out", "fresh.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = d.join("spec.toml");
    let mut child = Command::new(BIN)
        .current_dir(&d)
        .args(["sweep", p.to_str().unwrap(), "--quiet", "--threads", "1", "--out", "killed.csv"])
        .spawn()
        .unwrap();
    let partial = d.join("killed.csv.partial");
    let t0 = Instant::now();
    // kill once at least two rows are on disk (header + 2), before the sweep ends
    loop {
        let rows = std::fs::read_to_string(&partial).map(|s| s.lines().count()).unwrap_or(0);
        if rows >= 3 || t0.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    if d.join("killed.csv").exists() {
        eprintln!("the sweep finished before the kill; the resume below is trivial");
    } else {
        let rows = std::fs::read_to_string(&partial).unwrap().lines().count() - 1;
        assert!((2..8).contains(&rows), "{rows} rows at the kill");
    }
    let o = sweep(&d, &text, &["--threads", "2", "--out", "killed.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(d.join("fresh.csv")).unwrap(), std::fs::read(d.join("killed.csv")).unwrap());
    assert!(!partial.exists());
}

#[test]
fn cli_shards_merge_to_the_unsharded_csv() {
    let d = dir("merge");
    let text = spec(6.0, AXES);
    let o = sweep(&d, &text, &["--out", "one.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut shards = vec![];
    for k in 0..3 {
        let o = sweep(&d, &text, &["--shard", &format!("{k}/3")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        shards.push(format!("out/t.shard-{k}-of-3.csv"));
    }
    let o = Command::new(BIN)
        .current_dir(&d)
        .arg("merge")
        .args(&shards)
        .args(["--out", "merged.csv", "--spec", "spec.toml"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(d.join("one.csv")).unwrap(), std::fs::read(d.join("merged.csv")).unwrap());
    // a missing shard: merge fails naming the missing points
    let o = Command::new(BIN)
        .current_dir(&d)
        .args(["merge", &shards[0], &shards[2], "--out", "m2.csv", "--spec", "spec.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
    // without --spec the shards' records tell the split: the last shard missing is refused
    // too, as are shards of two splits; all of them merge to the unsharded CSV
    let bare = |names: &[String], out: &str| {
        Command::new(BIN).current_dir(&d).arg("merge").args(names).args(["--out", out]).output().unwrap()
    };
    let o = bare(&shards[..2], "m3.csv");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("shard 2/3 missing"), "{err}");
    assert!(!d.join("m3.csv").exists());
    let o = sweep(&d, &text, &["--shard", "1/2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mixed = [shards[0].clone(), "out/t.shard-1-of-2.csv".into(), shards[2].clone()];
    let o = bare(&mixed, "m4.csv");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("t.shard-1-of-2.csv: is shard 1 of 2"), "{err}");
    let o = bare(&shards, "m5.csv");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(d.join("one.csv")).unwrap(), std::fs::read(d.join("m5.csv")).unwrap());
    // bad --shard
    let o = sweep(&d, &text, &["--shard", "3/3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard"));
}

#[test]
fn check_and_print_out_run_nothing_and_name_the_outputs() {
    let d = dir("check");
    let fig = "\n[[figure]]\nkind = \"heatmap\"\nfile = \"out/map.png\"\nx = \"drive.beta\"\ny = \"grains.n\"\n";
    let full = "\n[full]\nset = { \"run.periods\" = 5.0 }\n";
    let text = spec(6.0, &format!("{AXES}{full}{fig}")).replace("out = \"out/t\"", "out = 'out/t' # prefix");
    let o = sweep(&d, &text, &["--check"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("8 points"));
    let print = |extra: &[&str]| {
        let o = sweep(&d, &text, &[&["--print-out"], extra].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    assert_eq!(print(&[]), "out/t.csv\n");
    assert_eq!(print(&["--full"]), "out/t_full.csv\n");
    assert_eq!(print(&["--shard", "2/5"]), "out/t.shard-2-of-5.csv\n");
    assert!(!d.join("out").exists(), "--check or --print-out wrote output");
    // a point whose grains cannot be placed is found by --check, before any run
    let o = sweep(&d, &text.replace("values = [30, 50]", "values = [30, 5000]"), &["--check"]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("point"), "{err}");
    // --full draws its own figure: the default-resolution one is not overwritten
    let o = sweep(&d, &text, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = std::fs::read(d.join("out/map.png")).unwrap();
    let o = sweep(&d, &text, &["--full"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(d.join("out/t_full.csv").exists() && d.join("out/map_full.png").exists());
    assert_eq!(std::fs::read(d.join("out/map.png")).unwrap(), png);
    // a [full] that names the default prefix is refused
    let same = text.replace("[full]\n", "[full]\nout = \"out/t\"\n");
    let o = sweep(&d, &same, &["--full", "--check"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("full.out"));
}

#[test]
fn merge_refuses_a_shard_run_with_another_spec_naming_the_key() {
    let d = dir("record");
    let text = spec(6.0, AXES);
    for k in 0..2 {
        let t = if k == 1 { text.replace("warmup = 2.0", "warmup = 3.0") } else { text.clone() };
        let o = sweep(&d, &t, &["--shard", &format!("{k}/2")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    std::fs::write(d.join("spec.toml"), &text).unwrap();
    let merge = |extra: &[&str]| {
        Command::new(BIN)
            .current_dir(&d)
            .args([
                "merge",
                "out/t.shard-0-of-2.csv",
                "out/t.shard-1-of-2.csv",
                "--out",
                "m.csv",
                "--spec",
                "spec.toml",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let o = merge(&[]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("shard-1-of-2") && err.contains("run.warmup"), "{err}");
    assert!(!d.join("m.csv").exists());
    // without --spec the shards' records are held to each other
    let o = Command::new(BIN)
        .current_dir(&d)
        .args(["merge", "out/t.shard-0-of-2.csv", "out/t.shard-1-of-2.csv", "--out", "m.csv"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("shard-1-of-2.csv: was run with another `run.warmup` than"), "{err}");
    assert!(!d.join("m.csv").exists());
    // a shard without its record (not finished by `sweep --shard`) is refused too
    let o = sweep(&d, &text, &["--shard", "1/2", "--fresh"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(merge(&[]).status.success());
    std::fs::remove_file(d.join("out/t.shard-0-of-2.csv.spec")).unwrap();
    let o = merge(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no spec record"));
}

#[test]
fn contradictory_flags_are_refused_naming_both() {
    let d = dir("flags");
    let text = spec(4.0, AXES);
    for (extra, needles) in [
        (&["--print-out", "--scene-of", "1"][..], &["--print-out", "--scene-of"][..]),
        (&["--check", "--scene-of", "1"], &["--check", "--scene-of"]),
        (&["--scene-of", "1", "--plot-only"], &["--scene-of", "--plot-only"]),
        (&["--scene-of", "1", "--fresh"], &["--scene-of", "--fresh"]),
        (&["--check", "--plot-only"], &["--check", "--plot-only"]),
        (&["--print-out", "--plot-only"], &["--print-out", "--plot-only"]),
        (&["--plot-only", "--fresh"], &["--plot-only", "--fresh"]),
        (&["--scene-of", "1", "--shard", "0/2"], &["--scene-of", "point 1", "--shard 0/2"]),
    ] {
        let o = sweep(&d, &text, extra);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.starts_with("error: ") && err.trim_end().lines().count() == 1, "{extra:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{extra:?}: `{n}` not in {err}");
        }
        assert!(o.stdout.is_empty(), "{extra:?}: {}", String::from_utf8_lossy(&o.stdout));
    }
    // a point of the shard is printed
    let o = sweep(&d, &text, &["--scene-of", "2", "--shard", "0/2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("# point 2 of"));
    // merge: --full picks the [full] variant of --spec
    let o = Command::new(BIN).current_dir(&d).args(["merge", "a.csv", "--out", "m.csv", "--full"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error: --full") && err.contains("--spec") && err.trim_end().lines().count() == 1, "{err}");
    assert!(!d.join("out").exists() && !d.join("m.csv").exists());
}

/// A point that stalls is kept, flagged truncated, with a warning on stderr; where stderr is
/// full the warning is lost, not the sweep (`eprintln!` there panicked the worker).
#[test]
fn a_stalled_point_is_kept_whether_or_not_its_warning_can_be_written() {
    // plastic grains without a TC window: the inelastic collapse of hard spheres, at once
    let text = spec(4.0, "[[axis]]\nkey = \"grains.n\"\nvalues = [30]\n")
        .replace("tc = 1e-5, chatter_window = 1e-9", "tc = 0.0, chatter_window = 0.0")
        .replace("grain_grain = { rn = 0.91", "grain_grain = { rn = 0.0");
    for full in [false, true] {
        let d = dir(if full { "stall-full" } else { "stall" });
        let p = d.join("spec.toml");
        std::fs::write(&p, &text).unwrap();
        let mut c = Command::new(BIN);
        c.current_dir(&d).arg("sweep").arg(&p).arg("--quiet");
        if full {
            c.stderr(std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap());
        }
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{err}");
        if !full {
            assert!(err.contains("warning: point 0:") && err.contains("tc = 0"), "{err}");
        }
        let csv = std::fs::read_to_string(d.join("out/t.csv")).unwrap();
        let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
        assert_eq!(row[col("truncated")], "1", "{csv}");
        assert!(row[col("t_end")].parse::<f64>().unwrap() < 4.0, "{csv}");
    }
}

/// A finished sweep is rerun only to say so: its CSV must still hold every point (with a row
/// deleted since, it was called complete and its figures drawn from seven points of eight).
#[test]
fn a_finished_csv_missing_a_row_is_not_complete() {
    let d = dir("deleted-row");
    let text = spec(4.0, AXES);
    let o = sweep(&d, &text, &["--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = sweep(&d, &text, &[]);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stderr).contains("is complete"));
    let csv = d.join("out/t.csv");
    let full = std::fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<&str> = full.lines().collect();
    lines.remove(3);
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let o = sweep(&d, &text, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("7 of 8 points present (missing e.g. 2)") && err.contains("--fresh"), "{err}");
    assert!(!err.contains("is complete"), "{err}");
    let o = sweep(&d, &text, &["--fresh"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), full);
}

/// A trace directory blocked by a file is refused before any point runs, by `--check` too,
/// naming `trace.dir` (the traced point's work was lost to a raw "File exists").
#[test]
fn a_trace_directory_blocked_by_a_file_is_refused_before_any_point() {
    let d = dir("trace-blocked");
    std::fs::create_dir_all(d.join("swt")).unwrap();
    std::fs::write(d.join("swt/trace"), "a file").unwrap();
    let text = format!("{}\n[trace]\ndir = \"swt/trace\"\npoints = [0]\n", spec(4.0, AXES));
    for extra in [&["--check"][..], &[]] {
        let o = sweep(&d, &text, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("trace.dir") && err.contains("swt/trace exists and is not a directory"), "{err}");
        assert!(!d.join("out").exists(), "a point ran");
    }
}
