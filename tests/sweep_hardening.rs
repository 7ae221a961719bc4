//! Sweeps through the real binary and the library: an undefined value (a standard error of one
//! sample, c_y without y strips, any non-finite result) is an empty field, never NaN or inf;
//! output prefixes without a file name, a `[set]` key that an axis also sweeps, `max_periods`
//! below `run.periods` and a one-value axis with min ≠ max are refused before any run. Tiny
//! scenes (12σ × 4.65σ, 12 grains) keep it fast.
use shallowbox::edmd::batch::{self, BatchOpts};
use shallowbox::edmd::sweep::run::{run_sweep, Progress, SweepOpts, SweepSummary};
use shallowbox::edmd::sweep::spec::{load, Resolved};
use shallowbox::edmd::sweep::table::row;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sb-sweep-hard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sweep of two β values (`extra` goes before the scene; `tail` after the axes).
fn spec(extra: &str, periods: f64, warmup: f64, tail: &str) -> String {
    format!(
        r#"
out = "out/t"
seed = 3
blocks = 4
{extra}

[scene]
box = {{ lx = 12.0, ly = 4.65, height = 1.8 }}
drive = {{ profile = "parabolic", beta = 0.5, omega = 3.0, amp = 0.29 }}
grains = {{ n = 12 }}
grain_grain = {{ rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }}
grain_wall = {{ rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }}
run = {{ periods = {periods}, warmup = {warmup}, samples_per_period = 1, snapshot_every = 0, xyz_every = 0, checkpoint_every = 0, strip_width = 1.0, tc = 1e-5, chatter_window = 1e-9 }}

[[axis]]
key = "drive.beta"
values = [0.3, 0.5]
{tail}
"#
    )
}

fn run_in(d: &Path, args: &[&str]) -> Output {
    Command::new(BIN).current_dir(d).args(args).output().unwrap()
}

fn sweep(d: &Path, text: &str, extra: &[&str]) -> Output {
    std::fs::write(d.join("spec.toml"), text).unwrap();
    run_in(d, &[&["sweep", "spec.toml", "--quiet"], extra].concat())
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Exit 2 with one error line holding every needle; returns the line.
fn refused(o: &Output, needles: &[&str]) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    err
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn assert_finite_text(name: &str, text: &str) {
    for l in text.lines().skip(1) {
        for f in l.split(',') {
            assert!(f.is_empty() || f.parse::<f64>().is_ok_and(f64::is_finite), "{name}: field `{f}` in `{l}`");
        }
    }
}

/// The columns of a CSV's rows by name.
fn column(text: &str, name: &str) -> Vec<String> {
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let i = head.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    text.lines().skip(1).map(|l| l.split(',').nth(i).unwrap().to_string()).collect()
}

fn lib_run(r: &Resolved, csv: &Path, stop: Option<usize>) -> SweepSummary {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let o = SweepOpts { csv: csv.to_path_buf(), shard: None, fresh: false, stop_after: stop };
    pool.install(|| run_sweep(r, &o, &|_: Progress| {})).unwrap()
}

#[test]
fn a_standard_error_of_one_sample_is_an_empty_field() {
    // one sample averaged: stopped by the event cap, or a warm-up that leaves only the last
    for (name, text) in [
        ("cap", spec("max_events_per_point = 100", 20.0, 5.0, "")),
        ("warmup", spec("", 20.0, 19.99, "")),
        ("cap_y", spec("max_events_per_point = 100\ny_strips = true", 20.0, 5.0, "")),
    ] {
        let d = dir(&format!("one_{name}"));
        ok(&sweep(&d, &text, &[]));
        let csv = read(&d.join("out/t.csv"));
        assert_finite_text(name, &csv);
        assert_finite_text(name, &read(&d.join("out/t.timing.csv")));
        assert_eq!(column(&csv, "averaged"), ["1", "1"], "{name}: {csv}");
        let head: Vec<String> = csv.lines().next().unwrap().split(',').map(String::from).collect();
        for h in head.iter().filter(|h| h.ends_with("_se")) {
            assert_eq!(column(&csv, h), ["", ""], "{name}: {h}");
        }
        for h in ["c", "c_w2", "a1", "c_rand", "c_excess", "t_end"] {
            assert!(column(&csv, h).iter().all(|v| !v.is_empty()), "{name}: {h} empty");
        }
        // a partial run of such points resumes (its empty fields are valid) to the same bytes
        let r = load(&d.join("spec.toml")).unwrap().resolve(false).unwrap();
        let k = d.join("k.csv");
        assert!(!lib_run(&r, &k, Some(1)).finished);
        assert!(lib_run(&r, &k, None).finished);
        assert_eq!(read(&k), csv, "{name}");
    }
    // a normal run has its standard errors
    let d = dir("one_normal");
    ok(&sweep(&d, &spec("", 20.0, 5.0, ""), &[]));
    assert!(column(&read(&d.join("out/t.csv")), "c_se").iter().all(|v| !v.is_empty()));
}

/// Whatever a point's result holds, its row holds no NaN or inf: undefined values are empty.
#[test]
fn a_row_never_holds_nan_or_inf() {
    let d = dir("row");
    std::fs::write(d.join("spec.toml"), spec("y_strips = true", 8.0, 2.0, "")).unwrap();
    let r = load(&d.join("spec.toml")).unwrap().resolve(false).unwrap();
    let pt = r.point(0).unwrap();
    let opts = BatchOpts { blocks: r.blocks, y_strips: true, random_samples: r.random_samples, ..Default::default() };
    let mut b = batch::run(&pt.scene, &opts).unwrap();
    let good = row(&r, 0, &pt.values, &pt.scene, &b);
    assert!(!good.split(',').any(str::is_empty), "{good}");
    let ncol = good.split(',').count();
    b.c_rand = f64::NAN;
    b.e_h = f64::INFINITY;
    b.e_v = f64::NEG_INFINITY;
    b.a1 = f64::NAN;
    b.a1_se = f64::INFINITY;
    b.t_avg_from = f64::NAN;
    b.c_widths[1].mean = f64::INFINITY;
    if let Some(cy) = b.cy.as_mut() {
        cy.se = f64::NAN;
    }
    let bad = row(&r, 0, &pt.values, &pt.scene, &b);
    assert_eq!(bad.split(',').count(), ncol, "{bad}");
    assert_finite_text("row", &format!("head\n{bad}"));
    // c_rand, c − c_rand, e_horizontal, e_vertical, a1, a1_se, t_avg_from, c_w2, cy_se
    assert_eq!(bad.split(',').filter(|f| f.is_empty()).count(), 9, "{bad}");
}

#[test]
fn trace_time_series_leave_c_y_empty_without_y_strips() {
    let trace = "\n[trace]\ndir = \"tr\"\npoints = [0]\n";
    let d = dir("trace");
    ok(&sweep(&d, &spec("", 8.0, 2.0, trace), &[]));
    let ts = read(&d.join("tr/point_0000_timeseries.csv"));
    assert_finite_text("timeseries", &ts);
    assert!(ts.lines().count() > 2);
    assert!(column(&ts, "c_y").iter().all(String::is_empty), "{ts}");
    assert!(column(&ts, "c_x").iter().all(|v| !v.is_empty()), "{ts}");
    // with y strips the column is there
    let d = dir("trace_y");
    ok(&sweep(&d, &spec("y_strips = true", 8.0, 2.0, trace), &[]));
    let ts = read(&d.join("tr/point_0000_timeseries.csv"));
    assert!(column(&ts, "c_y").iter().all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)), "{ts}");
    // and --plot-only redraws the contrast plot from it
    std::fs::remove_file(d.join("tr/point_0000_contrast.png")).unwrap();
    ok(&sweep(&d, &spec("y_strips = true", 8.0, 2.0, trace), &["--plot-only"]));
    assert!(d.join("tr/point_0000_contrast.png").exists());
}

#[test]
fn an_out_prefix_without_a_file_name_is_refused() {
    let d = dir("prefix");
    std::fs::create_dir_all(d.join("adir")).unwrap();
    let text = spec("", 8.0, 2.0, "");
    for (out, needle) in [
        ("/", "no file name"),
        ("res/", "no file name"),
        (".", "no file name"),
        ("res/..", "no file name"),
        ("adir", "is a directory"),
        ("./adir", "is a directory"),
    ] {
        let t = text.replace("out = \"out/t\"", &format!("out = \"{out}\""));
        for extra in [&["--check"][..], &[], &["--print-out"]] {
            refused(&sweep(&d, &t, extra), &["out", needle, out]);
        }
    }
    let full = format!("{text}\n[full]\nout = \"adir\"\n");
    refused(&sweep(&d, &full, &["--full", "--check"]), &["full.out", "is a directory"]);
    let mut names: Vec<String> =
        std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    names.sort();
    assert_eq!(names, ["adir", "spec.toml"]);
    assert!(std::fs::read_dir(d.join("adir")).unwrap().next().is_none());
}

#[test]
fn spec_conflicts_are_refused_naming_both_keys() {
    let d = dir("conflicts");
    let bad = |text: String, needles: &[&str]| {
        refused(&sweep(&d, &text, &["--check"]), needles);
        refused(&sweep(&d, &text, &[]), needles);
        assert!(!d.join("out").exists());
    };
    let base = spec("", 8.0, 2.0, "");
    // [set] of a swept key
    bad(base.replace("blocks = 4", "blocks = 4\n[set]\n\"drive.beta\" = 0.7"), &["axis[0].key", "set.\"drive.beta\""]);
    bad(base.replace("blocks = 4", "blocks = 4\n[set]\ndrive = { beta = 0.7 }"), &["axis[0].key", "drive.beta"]);
    bad(
        format!("{base}\n[[axis]]\nkey = \"grains.n_over_monolayer\"\nvalues = [0.2]\n")
            .replace("blocks = 4", "blocks = 4\n[set]\n\"grains.n\" = 20"),
        &["axis[1].key", "set.\"grains.n\""],
    );
    let full = format!("{base}\n[full]\nset = {{ \"drive.beta\" = 0.7 }}\n");
    refused(&sweep(&d, &full, &["--full", "--check"]), &["axis[0].key", "full.set.\"drive.beta\""]);
    ok(&sweep(&d, &full, &["--check"]));
    // max_periods below run.periods
    bad(spec("max_periods = 4.0", 8.0, 2.0, ""), &["max_periods = 4", "run.periods = 8"]);
    let swept = "[[axis]]\nkey = \"run.periods\"\nvalues = [4.0, 16.0]\n";
    bad(spec("max_periods = 10.0", 8.0, 2.0, swept), &["max_periods = 10", "run.periods = 16", "point 1"]);
    ok(&sweep(&d, &spec("max_periods = 8.0", 8.0, 2.0, ""), &["--check"]));
    let full = format!("{}\n[full]\nset = {{ \"run.periods\" = 16.0 }}\n", spec("max_periods = 10.0", 8.0, 2.0, ""));
    refused(&sweep(&d, &full, &["--full", "--check"]), &["max_periods = 10", "run.periods = 16"]);
    let full = full.replace("[full]\n", "[full]\nmax_periods = 16.0\n");
    ok(&sweep(&d, &full, &["--full", "--check"]));
    let zero = full.replace("max_periods = 16.0", "max_periods = 0.0");
    refused(&sweep(&d, &zero, &["--full", "--check"]), &["full.max_periods = 0"]);
    // one value with min ≠ max
    bad(
        base.replace("values = [0.3, 0.5]", "min = 0.3\nmax = 0.5\nn = 1"),
        &["axis[0].max", "differs from min = 0.3", "n = 1"],
    );
    ok(&sweep(&d, &base.replace("values = [0.3, 0.5]", "min = 0.3\nmax = 0.3\nn = 1"), &["--check"]));
}
