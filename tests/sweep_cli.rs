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
        .replace("tc = 1e-5", "tc = 0.0")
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

/// Run `args` in `d`, killed after `secs` (a read without end or a FIFO's open would hang):
/// the exit code and stderr, or None on the timeout.
fn run_bounded(d: &Path, args: &[&str], secs: u64) -> Option<(Option<i32>, String)> {
    let mut child = Command::new(BIN)
        .current_dir(d)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            return Some((st.code(), err));
        }
        if t0.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn mkfifo(p: &Path) {
    let _ = std::fs::remove_file(p);
    assert!(Command::new("mkfifo").arg(p).status().unwrap().success(), "mkfifo {}", p.display());
}

/// A partial run's files that are not regular files (a link to `/dev/zero`, which never ends,
/// or a FIFO, whose open waits for a writer) are refused at once in one line naming the file,
/// as is a seal emptied under rows: none is read without end, waited on, or taken for missing.
#[test]
fn partial_files_that_are_not_regular_files_are_refused_at_once() {
    let d = dir("irregular");
    let text = spec(4.0, "[[axis]]\nkey = \"drive.beta\"\nvalues = [0.3, 0.6]\n");
    let o = sweep(&d, &text, &["--out", "a.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let record = std::fs::read(d.join("a.csv.spec")).unwrap();
    // a partial run of b.csv: its marker (the finished record's text), header and first row
    let (part, marker, seal) = (d.join("b.csv.partial"), d.join("b.csv.spec.partial"), d.join("b.csv.partial.seal"));
    let setup = |partial_text: &str| {
        for f in [&part, &marker, &seal] {
            let _ = std::fs::remove_file(f);
        }
        std::fs::write(&part, partial_text).unwrap();
        std::fs::write(&marker, &record).unwrap();
    };
    let first_two: String = a.lines().take(2).map(|l| format!("{l}\n")).collect();
    let args = ["sweep", "spec.toml", "--quiet", "--out", "b.csv"];
    let expect = |what: &str, needle: &str| {
        let (code, err) = run_bounded(&d, &args, 30).unwrap_or_else(|| panic!("{what}: no end within 30 s"));
        assert_eq!(code, Some(2), "{what}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
        assert!(err.contains(needle), "{what}: `{needle}` not in {err}");
    };
    setup(&first_two);
    let _ = std::fs::remove_file(&part);
    std::os::unix::fs::symlink("/dev/zero", &part).unwrap();
    expect("partial linked to /dev/zero", "b.csv.partial: not a regular file");
    setup(&first_two);
    mkfifo(&part);
    expect("partial a FIFO", "b.csv.partial: not a regular file");
    setup(&first_two);
    mkfifo(&marker);
    expect("marker a FIFO", "b.csv.spec.partial: not a regular file");
    setup(&first_two);
    mkfifo(&seal);
    expect("seal a FIFO", "b.csv.partial.seal: not a regular file");
    setup(&first_two);
    std::fs::write(&seal, "").unwrap();
    expect("seal emptied", "is empty but the file holds rows");
    // the same files, regular and whole, resume to the unbroken CSV
    for f in [&part, &marker, &seal] {
        let _ = std::fs::remove_file(f);
    }
    let o = sweep(&d, &text, &["--out", "b.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(d.join("b.csv")).unwrap(), a);
}

/// Points that `trace.points` names only after they were run (a rerun of a finished sweep, or
/// a resume) are traced then, with the bytes a sweep that traced them from the start writes;
/// `--plot-only` redraws the traces of the spec's points only.
#[test]
fn points_named_in_the_trace_after_their_run_are_traced() {
    let d = dir("retrace");
    let with = |points: &str, out: &str| {
        format!(
            "{}\n[trace]\ndir = \"{out}/trace\"\npoints = [{points}]\nsnapshot_every = 2\n",
            spec(4.0, "[[axis]]\nkey = \"drive.beta\"\nvalues = [0.3, 0.6, 0.9]\n")
        )
    };
    let o = sweep(&d, &with("1", "late"), &["--out", "late/sw.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!d.join("late/trace/point_0000_timeseries.csv").exists());
    let o = sweep(&d, &with("0, 1", "late"), &["--out", "late/sw.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("traced 1 points run earlier"), "{said}");
    let o = sweep(&d, &with("0, 1", "early"), &["--out", "early/sw.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = |p: &str| {
        let mut v: Vec<String> = std::fs::read_dir(d.join(p))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names("late/trace"), names("early/trace"));
    assert!(names("early/trace").iter().any(|n| n.starts_with("point_0000_top_")), "{:?}", names("early/trace"));
    for f in names("early/trace") {
        let (x, y) = (d.join("late/trace").join(&f), d.join("early/trace").join(&f));
        assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap(), "{f}");
    }
    assert_eq!(std::fs::read(d.join("late/sw.csv")).unwrap(), std::fs::read(d.join("early/sw.csv")).unwrap());
    // a trace of another spec's point in the directory is not drawn
    std::fs::copy(d.join("early/trace/point_0000_timeseries.csv"), d.join("early/trace/point_0002_timeseries.csv"))
        .unwrap();
    let o = sweep(&d, &with("0, 1", "early"), &["--out", "early/sw.csv", "--plot-only"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!d.join("early/trace/point_0002_contrast.png").exists());
    let said = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("point_0000_contrast.png") && !said.contains("point_0002"), "{said}");
}

/// `--check` (and the run itself) refuse, naming `out`, an output whose files the run could not
/// create: a name that with its side files' suffixes is longer than a file name may be, or a
/// directory where no file can be made.
#[test]
fn outputs_that_cannot_be_written_are_refused_by_check() {
    let d = dir("unwritable");
    let axes = "[[axis]]\nkey = \"drive.beta\"\nvalues = [0.3]\n";
    // the longest side file is NAME.csv.partial.seal.partial: 25 bytes after the name
    let named = |n: usize| spec(4.0, axes).replace("out = \"out/t\"", &format!("out = \"o/{}\"", "a".repeat(n)));
    let o = sweep(&d, &named(230), &["--check"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for extra in [&["--check"][..], &[]] {
        let o = sweep(&d, &named(231), extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.starts_with("error: out:") && err.contains("a file name 256 bytes long"), "{err}");
        assert!(!d.join("o").exists(), "created its directory");
    }
    // a directory in which even root cannot create a file (where the system has one)
    let ro = Path::new("/sys/kernel");
    if ro.is_dir() && std::fs::File::create(ro.join("shallowbox-probe")).is_err() {
        let text = spec(4.0, axes).replace("out = \"out/t\"", "out = \"/sys/kernel/sb/t\"");
        let o = sweep(&d, &text, &["--check"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.starts_with("error: out: cannot create files in /sys/kernel"), "{err}");
        // the spec's `out` is not written where --out names another file
        let o = sweep(&d, &text, &["--out", "w.csv"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(d.join("w.csv").exists());
    }
}

/// `merge` refuses, naming `--out`, a merged CSV whose temporaries (NAME.csv.final.tmp, and the
/// timing sidecar's where the shards have one) would have longer names than a file may, before
/// writing anything; one byte shorter merges.
#[test]
fn merge_refuses_an_out_whose_files_cannot_be_named() {
    let d = dir("merge_long");
    std::fs::write(d.join("s0.csv"), "index,a\n0,1\n").unwrap();
    std::fs::write(d.join("s1.csv"), "index,a\n1,2\n").unwrap();
    let merge = |out: &str| {
        Command::new(BIN).current_dir(&d).args(["merge", "s0.csv", "s1.csv", "--out", out]).output().unwrap()
    };
    // NAME.csv.final.tmp: 14 bytes after NAME
    let o = merge(&format!("{}.csv", "m".repeat(242)));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.starts_with("error: --out:") && err.contains("a file name 256 bytes long"), "{err}");
    let ok = format!("{}.csv", "m".repeat(241));
    let o = merge(&ok);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(d.join(&ok)).unwrap(), "index,a\n0,1\n1,2\n");
    // with timing sidecars the sidecar's temporary (NAME.timing.csv.final.tmp, 21 bytes after NAME) is the longest
    std::fs::write(d.join("s0.timing.csv"), "index,wall\n0,1\n").unwrap();
    std::fs::write(d.join("s1.timing.csv"), "index,wall\n1,1\n").unwrap();
    let o = merge(&format!("{}.csv", "t".repeat(235)));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("a file name 256 bytes long"), "{err}");
    assert!(!std::fs::read_dir(&d).unwrap().any(|e| e.unwrap().file_name().to_string_lossy().starts_with("ttt")));
    let ok = format!("{}.csv", "t".repeat(234));
    assert!(merge(&ok).status.success());
    assert!(d.join(format!("{}.timing.csv", "t".repeat(234))).exists());
}
