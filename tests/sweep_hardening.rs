//! Bad sweep inputs and outputs through the real binary: an undefined value is an empty field,
//! never NaN or inf; a CSV, partial file or shard holding NaN, inf or text is refused naming the
//! file, line and column; `--plot-only` draws only from the spec's own complete CSV; no output
//! overwrites another output or an input; output prefixes without a file name, a `[set]` key
//! that an axis also sweeps, `max_periods` below `run.periods` and a one-value axis with
//! min ≠ max are refused before any run. Tiny scenes (12σ × 4.65σ, 12–40 grains) keep it fast.
use shallowbox::edmd::batch::{self, BatchOpts};
use shallowbox::edmd::sweep::run::{run_sweep, Progress, SweepOpts, SweepSummary};
use shallowbox::edmd::sweep::spec::{load, Resolved};
use shallowbox::edmd::sweep::table::{header as sweep_header, row};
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

const FIG: &str = "\n[[figure]]\nkind = \"curves\"\nfile = \"out/c.png\"\nx = \"drive.beta\"\n";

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

/// Replace field `name` of data line `k` (1 = first row) of a CSV text.
fn edit(text: &str, k: usize, name: &str, v: &str) -> String {
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let i = head.iter().position(|h| *h == name).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<&str> = lines[k].split(',').collect();
    f[i] = v;
    lines[k] = f.join(",");
    lines.join("\n") + "\n"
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
    // in the 12σ box 9σ strips fit once: that contrast alone is undefined
    let head = sweep_header(&r);
    let empty: Vec<&str> = good.split(',').zip(&head).filter(|(f, _)| f.is_empty()).map(|(_, h)| h.as_str()).collect();
    assert_eq!(empty, ["c_w9", "c_w9_se"], "{good}");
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
    // c_rand, c − c_rand, e_horizontal, e_vertical, a1, a1_se, t_avg_from, c_w2, cy_se, and
    // c_w9 ± s.e. as before
    assert_eq!(bad.split(',').filter(|f| f.is_empty()).count(), 11, "{bad}");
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

/// The bad values a fuzzer wrote into finished rows, each refused naming file, line and column.
const BAD: [&str; 6] = ["NaN", "inf", "-inf", "abc", "1e999", "0x1"];

#[test]
fn a_partial_row_with_nan_inf_or_text_is_not_resumed() {
    let d = dir("resume");
    let text = spec("", 8.0, 2.0, "");
    std::fs::write(d.join("spec.toml"), &text).unwrap();
    let r = load(&d.join("spec.toml")).unwrap().resolve(false).unwrap();
    let k = d.join("k.csv");
    assert!(!lib_run(&r, &k, Some(1)).finished);
    let partial = d.join("k.csv.partial");
    let saved = read(&partial);
    let marker = read(&d.join("k.csv.spec.partial"));
    let resume = || {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let o = SweepOpts { csv: k.clone(), shard: None, fresh: false, stop_after: None };
        pool.install(|| run_sweep(&r, &o, &|_: Progress| {}))
    };
    // sealed (as the sweep writes it): any changed byte is refused by its checksum
    let seal = d.join("k.csv.partial.seal");
    assert!(seal.exists());
    // (one digit of the last row's last field changed: the same length, so the seal reaches it)
    let mut flipped = saved.clone().into_bytes();
    let at = flipped.len() - 2 - flipped.iter().rev().skip(1).position(|b| b.is_ascii_digit()).unwrap();
    flipped[at] = if flipped[at] == b'7' { b'3' } else { b'7' };
    std::fs::write(&partial, &flipped).unwrap();
    let e = resume().unwrap_err().to_string();
    assert!(e.contains("k.csv.partial") && e.contains("checksum mismatch") && e.contains("--fresh"), "{e}");
    // without its seal (a partial from before seals were kept): the rows' own checks
    std::fs::remove_file(&seal).unwrap();
    for (col, v) in BAD.iter().map(|v| ("c", *v)).chain([
        ("c", ""),
        ("c_se", "-0.1"),
        ("e_vertical", "NaN"),
        ("events", "1.5"),
        ("converged", "2"),
        ("wall_seconds", ""),
        ("cpu_seconds", "inf"),
    ]) {
        std::fs::write(&partial, edit(&saved, 1, col, v)).unwrap();
        let e = resume().unwrap_err().to_string();
        for n in ["k.csv.partial line 2", &format!("column `{col}` is `{v}`"), "--fresh"] {
            assert!(e.contains(n), "{col} = {v}: `{n}` not in {e}");
        }
        assert!(!k.exists());
    }
    // empty where the value may be undefined: resumed
    std::fs::write(&partial, edit(&edit(&saved, 1, "c_se", ""), 1, "cpu_seconds", "")).unwrap();
    assert!(resume().unwrap().finished);
    // through the binary: one line
    std::fs::remove_file(&k).unwrap();
    std::fs::write(&partial, edit(&saved, 1, "c", "NaN")).unwrap();
    std::fs::write(d.join("k.csv.spec.partial"), &marker).unwrap();
    std::fs::write(d.join("spec.toml"), &text).unwrap();
    refused(&run_in(&d, &["sweep", "spec.toml", "--quiet", "--out", "k.csv"]), &["line 2", "column `c`", "--fresh"]);
    assert!(!k.exists());
}

/// Two finished shards of `text` in `d` (out/t.shard-K-of-2.csv).
fn shards(d: &Path, text: &str) -> [String; 2] {
    for k in 0..2 {
        ok(&sweep(d, text, &["--shard", &format!("{k}/2")]));
    }
    ["out/t.shard-0-of-2.csv".to_string(), "out/t.shard-1-of-2.csv".to_string()]
}

#[test]
fn merge_refuses_shard_rows_with_nan_inf_text_or_empty_values() {
    let d = dir("merge_rows");
    let text = spec("", 8.0, 2.0, "");
    let [s0, s1] = shards(&d, &text);
    let saved = read(&d.join(&s1));
    ok(&run_in(&d, &["merge", &s0, &s1, "--out", "m.csv", "--spec", "spec.toml"]));
    let good = read(&d.join("m.csv"));
    for (col, v) in BAD.iter().map(|v| ("c", *v)).chain([("c", ""), ("n_over_monolayer", ""), ("drive.beta", "NaN")]) {
        std::fs::write(d.join(&s1), edit(&saved, 1, col, v)).unwrap();
        for spec_args in [&["--spec", "spec.toml"][..], &[]] {
            let o = run_in(&d, &[&["merge", &s0, &s1, "--out", "m2.csv"], spec_args].concat());
            refused(&o, &["t.shard-1-of-2.csv line 2", &format!("column `{col}` is `{v}`")]);
            assert!(!d.join("m2.csv").exists());
        }
    }
    // the timing sidecars are checked too
    std::fs::write(d.join(&s1), &saved).unwrap();
    let tp = d.join("out/t.shard-1-of-2.timing.csv");
    let timing = read(&tp);
    std::fs::write(&tp, edit(&timing, 1, "wall_seconds", "NaN")).unwrap();
    refused(&run_in(&d, &["merge", &s0, &s1, "--out", "m3.csv"]), &["timing.csv line 2", "wall_seconds"]);
    std::fs::write(&tp, &timing).unwrap();
    // restored, it merges to the same CSV
    ok(&run_in(&d, &["merge", &s0, &s1, "--out", "m4.csv", "--spec", "spec.toml"]));
    assert_eq!(read(&d.join("m4.csv")), good);
}

#[test]
fn plot_only_draws_only_from_the_specs_own_complete_csv() {
    let d = dir("plot_only");
    let text = spec("", 8.0, 2.0, FIG);
    let plot = |extra: &[&str]| sweep(&d, &text, &[&["--plot-only"], extra].concat());
    // no CSV: an error naming it
    refused(&plot(&[]), &["out/t.csv", "does not exist"]);
    assert!(!d.join("out/c.png").exists());
    ok(&sweep(&d, &text, &[]));
    let csv_path = d.join("out/t.csv");
    let csv = read(&csv_path);
    std::fs::remove_file(d.join("out/c.png")).unwrap();
    ok(&plot(&[]));
    assert!(d.join("out/c.png").exists());
    let png = std::fs::read(d.join("out/c.png")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let cases: Vec<(String, Vec<String>)> = BAD
        .iter()
        .map(|v| (edit(&csv, 2, "c", v), vec!["line 3".to_string(), format!("column `c` is `{v}`")]))
        .chain([
            (format!("{}\n{}\n", lines[0], lines[1]), vec!["1 of 2 points".into(), "missing e.g. 1".into()]),
            (format!("{csv}{}\n", lines[2]), vec!["point 1 appears twice".into()]),
            (edit(&csv, 1, "drive.beta", "0.4"), vec!["point 0".into(), "other parameters".into()]),
            (edit(&csv, 1, "seed", "12"), vec!["point 0".into(), "another seed".into()]),
            (
                format!("{}\n{}\n{}\n", lines[0].replace(",c_se,", ",c_err,"), lines[1], lines[2]),
                vec!["columns".into()],
            ),
        ])
        .collect();
    for (bad, needles) in cases {
        std::fs::write(&csv_path, &bad).unwrap();
        let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
        refused(&plot(&[]), &needles);
        assert_eq!(std::fs::read(d.join("out/c.png")).unwrap(), png, "the figure was redrawn");
    }
    // a spec with nothing to draw
    refused(&sweep(&d, &spec("", 8.0, 2.0, ""), &["--plot-only"]), &["--plot-only", "nothing to draw"]);
}

#[test]
fn a_figure_never_overwrites_another_output_or_an_input() {
    let d = dir("figfile");
    let fig = |file: &str| format!("\n[[figure]]\nkind = \"curves\"\nfile = \"{file}\"\nx = \"drive.beta\"\n");
    let check = |tail: String, extra: &[&str], needles: &[&str]| {
        refused(&sweep(&d, &spec("", 8.0, 2.0, &tail), &[&["--check"], extra].concat()), needles);
        refused(&sweep(&d, &spec("", 8.0, 2.0, &tail), extra), needles);
        assert!(!d.join("out").exists(), "output written");
    };
    check(fig("out/t.csv"), &[], &["figure[0].file", "the sweep's CSV"]);
    check(fig("./out/../out/t.csv"), &[], &["figure[0].file", "the sweep's CSV"]);
    check(fig("out/t.timing.csv"), &[], &["figure[0].file", "timing sidecar"]);
    check(fig("out/t.csv.partial"), &[], &["figure[0].file", "partial"]);
    check(fig("out/t.shard-1-of-4.csv"), &[], &["figure[0].file", "shard"]);
    check(fig("x.csv"), &["--out", "x.csv"], &["figure[0].file", "the sweep's CSV"]);
    check(fig("x.timing.csv"), &["--out", "x.csv"], &["figure[0].file", "timing sidecar"]);
    check(fig("spec.toml"), &[], &["figure[0].file", "the spec file"]);
    check(format!("{}{}", fig("out/a.png"), fig("out/a.png")), &[], &["figure[1].file", "figure[0].file"]);
    check(format!("{}{}", fig("out/a.png"), fig("out/../out/a.png")), &[], &["figure[1].file", "figure[0].file"]);
    check(format!("{}\n[trace]\ndir = \"out/tr\"\n", fig("out/tr/point_0000_contrast.png")), &[], &["trace"]);
    // the CSV itself never replaces an input
    refused(&sweep(&d, &spec("", 8.0, 2.0, ""), &["--out", "spec.toml"]), &["--out", "the spec file"]);
    // and in merge: a figure over a shard or the merged CSV
    let [s0, s1] = shards(&d, &spec("", 8.0, 2.0, ""));
    for (file, needle) in [("m.csv", "the sweep's CSV"), ("out/t.shard-0-of-2.csv", "input shard")] {
        std::fs::write(d.join("spec.toml"), spec("", 8.0, 2.0, &fig(file))).unwrap();
        let before = read(&d.join(&s0));
        refused(
            &run_in(&d, &["merge", &s0, &s1, "--out", "m.csv", "--spec", "spec.toml"]),
            &["figure[0].file", needle],
        );
        assert_eq!(read(&d.join(&s0)), before);
        assert!(!d.join("m.csv").exists());
    }
}

#[test]
fn merge_out_never_overwrites_an_input() {
    let d = dir("merge_out");
    let [s0, s1] = shards(&d, &spec("", 8.0, 2.0, ""));
    let before = read(&d.join(&s0));
    let same = "./out/../out/t.shard-0-of-2.csv".to_string();
    let timing = "out/t.shard-1-of-2.timing.csv".to_string();
    for out in [&s0, &same, &timing] {
        for spec_args in [&["--spec", "spec.toml"][..], &[]] {
            let o = run_in(&d, &[&["merge", &s0, &s1, "--out", out.as_str()], spec_args].concat());
            refused(&o, &["--out", "overwrit"]);
            assert_eq!(read(&d.join(&s0)), before);
        }
    }
    // the merged CSV's timing sidecar would replace an input
    let o = run_in(&d, &["merge", &s0, &s1, "out/t.shard-0-of-2.timing.csv", "--out", "out/t.shard-0-of-2.csv"]);
    refused(&o, &["--out"]);
    // a symbolic link to an input is the input
    std::os::unix::fs::symlink(d.join(&s1), d.join("link.csv")).unwrap();
    refused(&run_in(&d, &["merge", &s0, &s1, "--out", "link.csv"]), &["--out", "overwrit"]);
    assert_eq!(read(&d.join(&s0)), before);
    ok(&run_in(&d, &["merge", &s0, &s1, "--out", "m.csv", "--spec", "spec.toml"]));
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
    // a density that rounds to no grain, and two densities that round to the same N
    let frac = |vals: &str| format!("{base}\n[[axis]]\nkey = \"grains.n_over_monolayer\"\nvalues = [{vals}]\n");
    bad(frac("0.2, 0.001"), &["grains.n_over_monolayer = 0.001", "grains.n = round(", ") = 0"]);
    bad(frac("0.2, 0.205"), &["axis[1] (grains.n_over_monolayer)", "values 0.2 and 0.205 both give grains.n = 12"]);
    ok(&sweep(&d, &frac("0.2, 0.25"), &["--check"]));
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

#[test]
fn shards_beyond_the_points_and_plotting_one_shard_are_refused() {
    let d = dir("shard_bounds");
    let text = spec("", 4.0, 1.0, FIG);
    // two points: three shards would leave one empty
    refused(&sweep(&d, &text, &["--shard", "2/3"]), &["--shard", "N ≤ 2"]);
    refused(&sweep(&d, &text, &["--shard", "0/1000000", "--check"]), &["--shard", "N ≤ 2"]);
    // a shard's CSV holds part of the points: the whole sweep's figures are drawn after a merge
    ok(&sweep(&d, &text, &["--shard", "0/2"]));
    refused(&sweep(&d, &text, &["--shard", "0/2", "--plot-only"]), &["--plot-only", "merge the shards"]);
    assert!(!d.join("out/c.png").exists(), "a figure was drawn from one shard");
}

/// A finished CSV is held to the spec it was run with: a rerun of an edited spec is refused
/// naming the changed key (its spec record, kept beside every finished CSV), not answered
/// "complete"; a CSV without a record is checked row by row; a shard killed as it finished,
/// with its partial record still there, keeps that record on the rerun, so that `merge --spec`
/// takes it.
#[test]
fn a_finished_csv_is_held_to_its_spec() {
    let d = dir("finished");
    let text = spec("", 4.0, 1.0, "");
    ok(&sweep(&d, &text, &[]));
    let csv = d.join("out/t.csv");
    let before = read(&csv);
    assert!(d.join("out/t.csv.spec").exists());
    // what a kill at the very end leaves (the marker, the seal) goes with the next rerun
    std::fs::write(d.join("out/t.csv.spec.partial"), read(&d.join("out/t.csv.spec"))).unwrap();
    std::fs::write(d.join("out/t.csv.partial.seal"), "").unwrap();
    ok(&sweep(&d, &text, &[]));
    assert!(!d.join("out/t.csv.spec.partial").exists() && !d.join("out/t.csv.partial.seal").exists());
    for (from, to, key) in [("seed = 3", "seed = 4", "`seed`"), ("periods = 4", "periods = 5", "run.periods")] {
        assert!(text.contains(from), "{from}");
        refused(&sweep(&d, &text.replacen(from, to, 1), &[]), &["out/t.csv", "another", key, "--fresh"]);
        assert_eq!(read(&csv), before);
    }
    // without a record (a CSV from before records were kept): its rows name another seed
    std::fs::remove_file(d.join("out/t.csv.spec")).unwrap();
    refused(&sweep(&d, &text.replacen("seed = 3", "seed = 4", 1), &[]), &["out/t.csv", "seed"]);
    ok(&sweep(&d, &text, &[]));
    // a shard whose finish was cut after the CSV, before its record: the partial record is kept
    let [s0, s1] = shards(&d, &text);
    std::fs::rename(d.join(format!("{s0}.spec")), d.join(format!("{s0}.spec.partial"))).unwrap();
    ok(&sweep(&d, &text, &["--shard", "0/2"]));
    assert!(d.join(format!("{s0}.spec")).exists() && !d.join(format!("{s0}.spec.partial")).exists());
    ok(&run_in(&d, &["merge", &s0, &s1, "--out", "m.csv", "--spec", "spec.toml"]));
    assert_eq!(read(&d.join("m.csv")), before);
}

#[test]
fn a_figure_linked_to_an_output_is_that_output() {
    let d = dir("figlink");
    let fig = |file: &str| format!("\n[[figure]]\nkind = \"curves\"\nfile = \"{file}\"\nx = \"drive.beta\"\n");
    std::fs::create_dir_all(d.join("out")).unwrap();
    // links to outputs not written yet: the CSV, its timing sidecar, through a second link
    std::os::unix::fs::symlink("t.csv", d.join("out/alias.png")).unwrap();
    std::os::unix::fs::symlink("alias.png", d.join("out/alias2.png")).unwrap();
    std::os::unix::fs::symlink("../out/t.timing.csv", d.join("out/time.png")).unwrap();
    for (file, needle) in [
        ("out/alias.png", "the sweep's CSV"),
        ("out/alias2.png", "the sweep's CSV"),
        ("out/time.png", "timing sidecar"),
    ] {
        let text = spec("", 8.0, 2.0, &fig(file));
        for extra in [&["--check"][..], &[]] {
            refused(&sweep(&d, &text, extra), &["figure[0].file", file, needle]);
        }
    }
    let mut left: Vec<String> =
        std::fs::read_dir(d.join("out")).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    left.sort();
    assert_eq!(left, ["alias.png", "alias2.png", "time.png"], "an output was written");
    // two figures through links to one file
    std::os::unix::fs::symlink("a.png", d.join("out/b.png")).unwrap();
    let text = spec("", 8.0, 2.0, &format!("{}{}", fig("out/a.png"), fig("out/b.png")));
    refused(&sweep(&d, &text, &["--check"]), &["figure[1].file", "figure[0].file"]);
}

#[test]
fn figures_that_draw_nothing_are_refused_naming_the_field() {
    let d = dir("figfields");
    let curves = |keys: &str| {
        format!(
            "{FIG}\n[[figure]]\nkind = \"curves\"\nfile = \"out/d.png\"\nx = \"drive.beta\"\n{keys}\n\n[[axis]]\nkey = \"grains.n\"\nvalues = [10, 12, 14]\n"
        )
    };
    for (keys, needles) in [
        (
            "series = \"grains.n\"\nonly = [10, 13]",
            &["error: figure[1].only[1]: 13 is not a value of axis grains.n (values: 10 12 14)"][..],
        ),
        ("series = \"grains.n\"\nonly = []", &["error: figure[1].only: empty"]),
        ("series = \"c\"", &["error: figure[1].series: `c` is not an axis", "drive.beta grains.n"]),
        ("only = [10]", &["error: figure[1].only", "series"]),
        (
            "series = \"grains.n\"\ncolors = [[0, 0, 0], [1, 1, 1]]",
            &["error: figure[1].colors: 2 colours for 3 curves"],
        ),
        (
            "series = \"grains.n\"\nonly = [12, 14]\ncolors = [[0, 0, 0]]",
            &["error: figure[1].colors: 1 colour for 2 curves"],
        ),
        ("colors = []", &["error: figure[1].colors: 0 colours for the one curve"]),
        // the figure's own index, once
        ("y = \"nope\"", &["error: figure[1].y: no column `nope`"]),
        ("ymin = 1.0\nymax = 0.5", &["error: figure[1].ymax", "ymin"]),
    ] {
        let text = spec("", 8.0, 2.0, &curves(keys));
        for extra in [&["--check"][..], &[]] {
            let err = refused(&sweep(&d, &text, extra), needles);
            assert!(!err.contains("figure[0]") && !err.contains("]: figure["), "{err}");
        }
        assert!(!d.join("out").exists(), "output written");
    }
    // the same keys drawing what exists pass
    for keys in ["series = \"grains.n\"\nonly = [10, 14.0]\ncolors = [[0, 0, 0], [1, 1, 1]]", "colors = [[0, 0, 0]]"] {
        ok(&sweep(&d, &spec("", 8.0, 2.0, &curves(keys)), &["--check"]));
    }
}

#[test]
fn merge_checks_rows_against_the_shard_records() {
    let d = dir("merge_records");
    let text = spec("", 8.0, 2.0, "\n[[axis]]\nkey = \"grains.n\"\nvalues = [10, 12]\n");
    let [s0, s1] = shards(&d, &text);
    let saved = read(&d.join(&s0));
    ok(&run_in(&d, &["merge", &s0, &s1, "--out", "m.csv"]));
    let good = read(&d.join("m.csv"));
    // an axis value, N, N/N_monolayer or seed changed; a point moved to another index or shard
    let cases: Vec<(String, &str)> = vec![
        (edit(&saved, 1, "drive.beta", "0.4"), "line 2: the row of point 0 is not the point its spec record"),
        (edit(&saved, 2, "grains.n", "14"), "line 3: the row of point 2 is not the point"),
        (edit(&saved, 1, "n", "11"), "line 2: the row of point 0"),
        (edit(&saved, 1, "n_over_monolayer", "0.5"), "line 2: the row of point 0"),
        (edit(&saved, 2, "seed", "12"), "line 3: the row of point 2"),
        (edit(&saved, 2, "index", "3"), "line 3: point 3 is not one of shard 0 of 2"),
    ];
    for (bad, needle) in cases {
        std::fs::write(d.join(&s0), &bad).unwrap();
        let o = run_in(&d, &["merge", &s0, &s1, "--out", "m2.csv"]);
        refused(&o, &["out/t.shard-0-of-2.csv", needle, "t.shard-0-of-2.csv.spec"]);
        assert!(!d.join("m2.csv").exists());
    }
    // records that agree but do not describe a sweep are named
    std::fs::write(d.join(&s0), &saved).unwrap();
    let recs = [d.join("out/t.shard-0-of-2.csv.spec"), d.join("out/t.shard-1-of-2.csv.spec")];
    let records = recs.clone().map(|r| read(&r));
    for (r, text) in recs.iter().zip(&records) {
        let bad = text.replace("\n  \"seed\": 3,", "\n  \"seed\": \"three\",");
        assert_ne!(&bad, text);
        std::fs::write(r, bad).unwrap();
    }
    refused(&run_in(&d, &["merge", &s0, &s1, "--out", "m2.csv"]), &["t.shard-0-of-2.csv", "spec record", "corrupt"]);
    for (r, text) in recs.iter().zip(&records) {
        std::fs::write(r, text).unwrap();
    }
    ok(&run_in(&d, &["merge", &s0, &s1, "--out", "m3.csv"]));
    assert_eq!(read(&d.join("m3.csv")), good);
}
