//! Bad and extreme inputs through the real binary: every one is refused before any work with one
//! `error:` line naming the field, or runs cleanly; derived quantities (Γ, ζ, ω, periods per
//! fall, scene memory) have working ranges; outputs never replace a device, FIFO or directory,
//! leave no `.partial` on failure, and a closed pipe is not an error.
mod support;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use support::Tmp;

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

fn run_in(dir: &Path, args: &[&str], bound: Duration) -> Output {
    support::run_bounded(dir, args, bound)
}

/// Refused at once: exit 2, one stderr line starting `error:` that contains every needle.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) {
    let o = run_in(dir, args, Duration::from_secs(10));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "`{}`: {err}", args.join(" "));
    assert!(err.starts_with("error: ") && err.trim_end().lines().count() == 1, "`{}`: {err}", args.join(" "));
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{}`: `{n}` not in {err}", args.join(" "));
    }
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    v.sort();
    v
}

#[test]
fn derived_drive_quantities_outside_their_ranges_are_refused_at_once() {
    let t = Tmp::new("derived");
    let d = &t.0;
    // A and ω finite, Γ = Aω² not
    refused(d, &["orbit", "--profile", "sine", "--amp", "1e300", "--omega", "1e300"], &["--amp", "1e300", "[0, 100]"]);
    refused(d, &["orbit", "--amp", "1e-6", "--omega", "1e6"], &["--omega", "[0.01, 10000]"]);
    refused(d, &["orbit", "--gamma", "1e9", "--zeta", "1"], &["--gamma = 1e9", "(0, 1000000]"]);
    // a drive quantity refused alone states its real working range, not (0, inf)
    refused(d, &["orbit", "--amp", "0", "--zeta", "3"], &["--amp = 0", "(0, 100]"]);
    refused(d, &["orbit", "--omega", "8", "--zeta", "1e4"], &["--zeta = 10000", "[0, 1000]"]);
    refused(d, &["orbit", "--amp", "50", "--omega", "500"], &["Γ = Aω² (from --amp, --omega)", "[0, 1000000]"]);
    refused(d, &["orbit", "--amp", "20", "--omega", "300"], &["Γ = Aω² (from --amp, --omega)"]);
    refused(d, &["orbit", "--amp", "1e-5", "--omega", "1e4", "--height", "100"], &["free fall"]);
    refused(d, &["classify", "--omega", "10", "--gamma", "1e4", "--zeta", "1"], &["give exactly two"]);
    refused(d, &["orbit", "--amp", "0.3", "--omega", "8", "--height", "1e300"], &["--height", "1e300", "(1, 100]"]);
    refused(d, &["orbit", "--amp", "1e-2", "--omega", "1e3", "--gravity", "1e-4", "--height", "2"], &["free fall"]);
    refused(d, &["orbit", "--profile", "parabolic", "--beta", "1e-300", "--amp", "0.3", "--omega", "8"], &["--beta"]);
    refused(d, &["orbit", "--profile", "sawtooth", "--v0-wall", "1e300"], &["--v0-wall", "[0, 1000]"]);
    refused(d, &["orbit", "--amp", "0.3", "--omega", "8", "--v0-wall", "2"], &["--v0-wall", "sawtooth only"]);
    refused(d, &["orbit", "--amp", "0.3", "--omega", "8", "--v0", "1e200"], &["--v0"]);
    refused(d, &["classify", "--amp", "0.3", "--omega", "8", "--ics", "100000000000"], &["--ics"]);
    // flags that do not parse are one line too
    refused(d, &["orbit", "--rn", "abc"], &["--rn", "abc"]);
    refused(d, &["orbit", "--impacts", "-1"], &["-1"]);
    refused(d, &["orbit", "--bogus", "1"], &["--bogus"]);
    // the ends of the ranges run, quickly
    for args in [
        ["--gamma", "1e6", "--zeta", "1e2", "--height", "1.82"],
        ["--amp", "1e-2", "--omega", "1e3", "--height", "100"],
        ["--amp", "5e-5", "--zeta", "0.5", "--height", "1.82"],
        ["--amp", "1e-8", "--omega", "1e3", "--gravity", "0"],
    ] {
        let mut a = vec!["classify", "--ics", "4"];
        a.extend(args);
        let o = run_in(d, &a, Duration::from_secs(20));
        assert!(o.status.success(), "{a:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn scenes_with_extreme_values_are_refused_before_allocating() {
    let t = Tmp::new("scene");
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/fig5_beta01.toml")).unwrap();
    for (from, to, needles) in [
        ("amp = 0.29", "amp = 1e10", &["drive.amp", "1e10"][..]),
        ("lx = 90.01", "lx = 1e12", &["box.lx", "[3, 10000]"][..]),
        ("init_speed = 1.0", "init_speed = 1e200", &["grains.init_speed", "[0, 1000]"][..]),
        ("strip_width = 1.0", "strip_width = 1e-9", &["run.strip_width", "strips"][..]),
        ("samples_per_period = 1", "samples_per_period = 100000", &["run.samples_per_period"][..]),
        // no sample after t = 0, and a run that would end between two samples
        (
            "periods = 10000.0\nwarmup = 2000.0",
            "periods = 0.05\nwarmup = 0.0",
            &["run.periods × run.samples_per_period", "[1, 1e7]"][..],
        ),
        (
            "periods = 10000.0\nwarmup = 2000.0",
            "periods = 2.4\nwarmup = 0.0",
            &["run.periods × run.samples_per_period", "2.4", "whole number"][..],
        ),
    ] {
        assert!(base.contains(from));
        let spec = t.spec(&base.replace(from, to));
        let out = t.path("out");
        refused(&t.0, &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"], needles);
        assert!(!out.exists(), "{to}: a refused scene created its output directory");
    }
    // sides within bounds, and grains that fit the box but not the memory
    let big =
        base.replace("lx = 90.01", "lx = 1e4").replace("ly = 4.65", "ly = 1e4").replace("n = 410", "n = 150000000");
    let spec = t.spec(&big);
    let out = t.path("out");
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
        &["box.lx × box.ly, grains.n", "bytes"],
    );
    assert!(!out.exists());
}

#[test]
fn specs_are_checked_whole_before_any_work() {
    let t = Tmp::new("specs");
    let root = env!("CARGO_MANIFEST_DIR");
    let read = |p: &str| std::fs::read_to_string(format!("{root}/{p}")).unwrap();
    let go = |cmd: &str, text: String, needles: &[&str]| {
        let spec = t.spec(&text);
        let out = t.path("o");
        refused(&t.0, &[cmd, spec.to_str().unwrap(), "--out", out.to_str().unwrap()], needles);
        assert_eq!(files_in(&t.0), vec!["spec.toml".to_string()], "{cmd}: files left by a refused run");
    };
    let bif = read("maps/fig2_right.toml");
    go("bifurcation", bif.replace("top_range = [-32.0, 2.0]", "top_range = [-32.0, 2.0, 5.0]"), &["2 values", "got 3"]);
    go("bifurcation", bif.replace("top_range = [-32.0, 2.0]", "top_range = [2.0, -32.0]"), &["top_range[1]"]);
    // a range beyond any velocity, or too narrow for tick labels (one was drawn as "NaN")
    go(
        "bifurcation",
        bif.replace("top_range = [-32.0, 2.0]", "top_range = [-1e308, 1e308]"),
        &["top_range[0] = -1e308", "[-10000, 10000]"],
    );
    go(
        "bifurcation",
        bif.replace("top_range = [-32.0, 2.0]", "top_range = [0.0, 1e-300]"),
        &["top_range[1]", "by at least 1e-9"],
    );
    let val = read("maps/validate_beta_half.toml");
    go("validate", val.replace("thresholds = [0.01, 0.05]", "thresholds = []"), &["thresholds", "0 values"]);
    go(
        "validate",
        val.replace("thresholds = [0.01, 0.05]", "thresholds = [0.01, 1e308]"),
        &["thresholds[1] = 1e308", "[1e-6, 10]"],
    );
    go(
        "validate",
        val.replace("thresholds = [0.01, 0.05]", "thresholds = [0.05, 0.01]"),
        &["thresholds[1]", "increasing"],
    );
    go(
        "validate",
        val.replace("thresholds = [0.01, 0.05]", "thresholds = [0.05, 0.05]"),
        &["thresholds[1]", "increasing"],
    );
    let map = read("maps/azeta_small_ci.toml");
    go("map", map.replace("[fixed]", "[fixed]\nv0_wall = 2.0"), &["v0_wall", "sawtooth only"]);
    go("map", map.replace("n = 60", "n = 20000"), &["x.n × y.n"]);
    go(
        "map",
        map.replace("profile = \"sine\"", "profile = \"parabolic\"")
            + "\n[panels]\nparam = \"beta\"\nvalues = [0.5, 0.2, 0.5]\ncols = 3\n",
        &["panels.values[2]", "given twice"],
    );
    go(
        "map",
        map.replace("profile = \"sine\"", "profile = \"parabolic\"")
            + &format!(
                "\n[panels]\nparam = \"beta\"\nvalues = [{}]\ncols = 1000\n",
                (0..1000).map(|k| format!("{}", 0.3 + k as f64 * 1e-4)).collect::<Vec<_>>().join(", ")
            ),
        &["panels.cols", "image size"],
    );
    go("map", map.clone() + "\n[classify]\ncap = 100000000000\n", &["classify.cap"]);
    go("map", map.clone() + "\n[classify]\nlyap_impacts = 0\n", &["classify.lyap_impacts = 0", "[1000, 1e9]"]);
    // a budget beyond any run's time would hang a pixel that has a target error to meet
    go(
        "map",
        map + "\n[classify]\nlyap_impacts = 18446744073709551615\nlyap_rel_se = 1e-9\n",
        &["classify.lyap_impacts = 18446744073709551615", "[1000, 1e9]"],
    );
    let curves = read("maps/azeta_sine_curves.toml");
    go(
        "map",
        curves.replacen("start = [0.1, 3.0]", "start = [0.1, 3.0, 1.0]", 1),
        &["spec.toml:34:", "2 values, got 3"],
    );
    go("map", curves.replacen("impacts = 2", "impacts = 0", 1), &["curves[0].impacts = 0", "[1, 96]"]);
    go("map", curves.replacen("color = [230, 140, 0]", "color = [230, 140]", 1), &["3 values, got 2"]);
    // a value of the wrong type is named by its key (in its table, in a list of tables)
    go("map", curves.replacen("start = [0.1, 3.0]", "start = [0.1, 3.0, 1.0]", 1), &["spec.toml:34: curves[0].start:"]);
    go(
        "map",
        curves.replacen("impacts = 2", "impacts = 2.5", 1),
        &["curves[0].impacts:", "a non-negative whole number"],
    );
    go("map", map_text(&read, "ics = 4", "ics = -4"), &["spec.toml:5: ics:", "a non-negative whole number"]);
    let scene = read("maps/fig5_beta01.toml");
    // the error names the line of the key
    let line = scene.lines().position(|l| l.starts_with("n = 410")).unwrap() + 1;
    let at = format!("spec.toml:{line}: grains.n:");
    go("edmd", scene.replace("n = 410", "n = 41.5"), &[at.as_str(), "a non-negative whole number"]);
    go(
        "edmd",
        scene.replace("samples_per_period = 1", "samples_per_period = \"one\""),
        &["run.samples_per_period:", "a non-negative whole number"],
    );
}

fn map_text(read: &dyn Fn(&str) -> String, from: &str, to: &str) -> String {
    let text = read("maps/azeta_small_ci.toml");
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

fn tiny_sweep(dir: &Path) -> String {
    let s = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/sweep_fig6.toml")).unwrap();
    let figs = dir.join("fig");
    s.replace("out = \"results/sweeps/fig6\"", &format!("out = \"{}/sw\"", dir.display()))
        .replace("periods = 500.0", "periods = 2.0")
        .replace("warmup = 150.0", "warmup = 1.0")
        .replace("min = 0.08\nmax = 0.92\nn = 13", "values = [0.3, 0.5]")
        .replace("only = [0.22, 0.5, 0.78]", "only = [0.3, 0.5]")
        .replace("min = 0.4\nmax = 1.2\nn = 17", "min = 0.2\nmax = 0.2\nn = 1")
        .replace("max_periods = 1000.0", "max_periods = 4.0")
        .replace("n = 410\n", "n = 80\n")
        .replace("results/sweeps", figs.to_str().unwrap())
}

#[test]
fn sweep_figure_and_output_errors_come_before_the_runs() {
    let t = Tmp::new("sweep");
    let base = tiny_sweep(&t.0);
    let go = |text: String, needles: &[&str]| {
        let spec = t.spec(&text);
        refused(&t.0, &["sweep", spec.to_str().unwrap(), "--quiet"], needles);
        assert_eq!(files_in(&t.0), vec!["spec.toml".to_string()]);
    };
    go(base.replace("zmin = 0.0", "zmin = 2.0"), &["error: figure[0].zmax", "zmin"]);
    go(base.replace("ymin = 0.0", "ymin = 2.0"), &["error: figure[3].ymax"]);
    go(base.replace("values = [0.3, 0.5]", "values = [0.5, 0.5]"), &["drive.beta", "twice"]);
    let out_line = base.lines().find(|l| l.starts_with("out = ")).unwrap().to_string();
    go(base.replace(&out_line, "out = \"\""), &["out", "empty"]);
    // a clean run writes no non-finite number, also in the timing sidecar
    let spec = t.spec(&base);
    let o = run_in(&t.0, &["sweep", spec.to_str().unwrap(), "--quiet"], Duration::from_secs(60));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["sw.csv", "sw.timing.csv"] {
        let text = std::fs::read_to_string(t.path(f)).unwrap();
        for bad in ["inf", "NaN", "nan"] {
            assert!(!text.contains(bad), "{f} holds {bad}:\n{text}");
        }
    }
    // the finished sweep run again with other axis values, or another scene key: the key is
    // named as the spec file writes it
    let spec = t.spec(
        &base.replace("values = [0.3, 0.5]", "values = [0.3, 0.6]").replace("only = [0.3, 0.5]", "only = [0.3, 0.6]"),
    );
    refused(&t.0, &["sweep", spec.to_str().unwrap(), "--quiet"], &["another `axis[0].values`", "--fresh"]);
    let spec = t.spec(&base.replace("warmup = 1.0", "warmup = 0.5"));
    refused(&t.0, &["sweep", spec.to_str().unwrap(), "--quiet"], &["another `run.warmup`"]);
}

#[test]
fn output_that_is_a_directory_is_refused_and_untouched() {
    let t = Tmp::new("dir");
    let d = t.path("adir");
    std::fs::create_dir(&d).unwrap();
    refused(&t.0, &["orbit", "--amp", "0.3", "--omega", "8", "--out", d.to_str().unwrap()], &["is a directory"]);
    assert!(d.is_dir());
    assert_eq!(files_in(&t.0), vec!["adir".to_string()]);
}

#[test]
fn output_prefixes_that_name_a_directory_are_refused() {
    let t = Tmp::new("prefix_dir");
    let d = t.path("adir");
    std::fs::create_dir(&d).unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let map = format!("{root}/maps/azeta_small_ci.toml");
    let traces = format!("{root}/maps/fig3_traces.toml");
    let bif = format!("{root}/maps/fig2_right.toml");
    let dir = d.display().to_string();
    for out in [format!("{dir}/"), dir.clone(), format!("{dir}/."), format!("{dir}/..")] {
        for (cmd, spec) in [("map", &map), ("trace", &traces), ("bifurcation", &bif)] {
            refused(&t.0, &[cmd, spec, "--out", &out], &["--out", "names a directory"]);
        }
    }
    // nothing beside the directory, nothing hidden in it
    assert_eq!(files_in(&t.0), vec!["adir".to_string()]);
    assert!(files_in(&d).is_empty());
    // the same for a map spec's `out`
    let text = std::fs::read_to_string(&map)
        .unwrap()
        .replace("out = \"results/maps/azeta_small_ci\"", &format!("out = \"{dir}/\""));
    let spec = t.spec(&text);
    refused(&t.0, &["map", spec.to_str().unwrap()], &["out", "names a directory"]);
}

#[test]
fn an_output_directory_blocked_by_a_file_is_named_before_any_work() {
    let t = Tmp::new("blocked_dir");
    std::fs::write(t.path("afile"), "").unwrap();
    let scene = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/fig5_beta05.toml")).unwrap();
    assert!(scene.contains("xyz_every = "), "the scene writes frames");
    let spec = t.spec(&scene);
    let under = t.path("afile").join("sub");
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", under.to_str().unwrap(), "--quiet"],
        &["afile exists and is not a directory"],
    );
    // a file where the frames' directory goes: refused before the first event, nothing written
    let out = t.path("run");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("xyz"), "").unwrap();
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
        &["xyz exists and is not a directory"],
    );
    assert_eq!(files_in(&out), vec!["xyz".to_string()]);
    // so without frames along the way (the last sample writes one), and with a table's name,
    // or its partial file's, taken by a directory: refused before any work, which a failing
    // write at the first checkpoint or the end would lose
    let no_frames = t.spec(&scene.replace("xyz_every = 5000", "xyz_every = 0"));
    refused(
        &t.0,
        &["edmd", no_frames.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
        &["xyz exists and is not a directory"],
    );
    for taken in ["timeseries.csv", "profile.csv", "checkpoint.bin.partial", "contrast.png"] {
        let out = t.path(&format!("taken-{taken}"));
        std::fs::create_dir_all(out.join(taken)).unwrap();
        refused(
            &t.0,
            &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
            &["--out", taken, "is a directory"],
        );
        assert_eq!(files_in(&out), vec![taken.to_string()]);
    }
    // a title too long for any figure
    let long = t.spec(&format!("title = \"{}\"\n{}", "x".repeat(20_000), scene.replace("title = ", "# title = ")));
    refused(
        &t.0,
        &["edmd", long.to_str().unwrap(), "--out", t.path("long").to_str().unwrap(), "--quiet"],
        &["title", "20000 characters", "at most 200"],
    );
}

#[test]
fn inputs_that_are_devices_fifos_or_directories_are_refused_at_once() {
    let t = Tmp::new("input_dev");
    // a spec of 64 MB or more is refused, so /dev/zero ends; a directory is named as such
    refused(&t.0, &["map", "/dev/zero"], &["/dev/zero", "larger than 64 MB"]);
    refused(&t.0, &["edmd", "/dev/zero", "--out", t.path("e0").to_str().unwrap()], &["/dev/zero", "larger than 64 MB"]);
    refused(&t.0, &["map", t.0.to_str().unwrap()], &["is a directory"]);
    // a start frame and a checkpoint must be regular files
    let scene = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/fig5_beta05.toml")).unwrap();
    let from = scene.replace("[grains]", "[grains]\nfrom = \"/dev/zero\"");
    let spec = t.spec(&from);
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", t.path("e1").to_str().unwrap(), "--quiet"],
        &["grains.from", "not a regular file"],
    );
    let spec = t.spec(&scene);
    let out = t.path("e2");
    std::fs::create_dir(&out).unwrap();
    std::os::unix::fs::symlink("/dev/zero", out.join("checkpoint.bin")).unwrap();
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"],
        &["checkpoint.bin", "not a regular file"],
    );
}

#[test]
fn negative_counts_are_refused_as_invalid_values_of_their_flag() {
    let t = Tmp::new("negative_counts");
    refused(&t.0, &["orbit", "--amp", "0.3", "--omega", "8", "--skip", "-1"], &["invalid value '-1' for '--skip"]);
    refused(&t.0, &["classify", "--amp", "0.3", "--omega", "8", "--ics", "-3"], &["invalid value '-3' for '--ics"]);
}

#[test]
fn classify_and_trace_bound_their_work_and_start_velocity() {
    let t = Tmp::new("bounds");
    let c = ["classify", "--profile", "parabolic", "--beta", "0.1", "--amp", "0.3", "--zeta", "3", "--ics", "1"];
    // 2^64 − 1 would wrap the confirmation's end and skip it
    for big in ["100000001", "18446744073709551615"] {
        let mut a = c.to_vec();
        a.extend(["--confirm", big]);
        refused(&t.0, &a, &["--confirm", "allowed [0, 1e8]"]);
    }
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/fig3_traces.toml")).unwrap();
    let v0 = text.lines().find(|l| l.starts_with("v0 ")).expect("fig3_traces.toml sets v0").to_string();
    let spec = t.spec(&text.replace(&v0, "v0 = 1e300"));
    refused(
        &t.0,
        &["trace", spec.to_str().unwrap(), "--out", t.path("tr").to_str().unwrap()],
        &["v0 = 1e300", "[-10000, 10000]"],
    );
}

#[test]
fn devices_and_fifos_are_written_as_streams_not_replaced() {
    let t = Tmp::new("stream");
    // through symlinks, so that a regression replaces the link and never the device itself
    let null = t.path("null");
    std::os::unix::fs::symlink("/dev/null", &null).unwrap();
    let o = run_in(
        &t.0,
        &["orbit", "--amp", "0.3", "--omega", "8", "--out", null.to_str().unwrap()],
        Duration::from_secs(10),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::symlink_metadata(&null).unwrap().file_type().is_symlink(), "the link was replaced");
    let full = t.path("full");
    std::os::unix::fs::symlink("/dev/full", &full).unwrap();
    refused(&t.0, &["orbit", "--amp", "0.3", "--omega", "8", "--out", full.to_str().unwrap()], &["No space left"]);
    assert!(std::fs::symlink_metadata(&full).unwrap().file_type().is_symlink());
    assert_eq!(files_in(&t.0), vec!["full".to_string(), "null".to_string()], "a .partial was left");
    // a FIFO gets the CSV and stays a FIFO
    let fifo = t.path("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let f = fifo.clone();
        std::thread::spawn(move || {
            let mut s = String::new();
            std::fs::File::open(&f).unwrap().read_to_string(&mut s).unwrap();
            s
        })
    };
    let o = run_in(
        &t.0,
        &["orbit", "--amp", "0.3", "--omega", "8", "--impacts", "5", "--out", fifo.to_str().unwrap()],
        Duration::from_secs(10),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = reader.join().unwrap();
    assert!(got.starts_with("n,t,phase,wall") && got.lines().count() == 6, "{got}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO was replaced");
}

#[test]
fn closed_pipe_ends_quietly_and_a_full_stdout_is_an_error_not_a_panic() {
    let mut c = Command::new(BIN)
        .args(["orbit", "--amp", "0.3", "--omega", "8", "--impacts", "100000000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut buf = [0u8; 64];
    c.stdout.take().unwrap().read_exact(&mut buf).unwrap();
    // stdout dropped: the reader is gone, as with `| head`
    let t0 = Instant::now();
    let o = c.wait_with_output().unwrap();
    assert!(t0.elapsed() < Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    for args in [
        &["classify", "--amp", "0.3", "--omega", "8", "--ics", "2"][..],
        &["classify", "--amp", "0.3", "--omega", "8", "--ics", "2", "--json"],
    ] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(BIN).args(args).stdout(full).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.starts_with("error: stdout") && !err.contains("panicked"), "{err}");
    }
}

/// A map's output prefix is a name, dots and all: `beta0.5` writes `beta0.5.csv` (it wrote
/// `beta0.csv`, the same file as `beta0.7`'s, as the prefix's `.5` was taken for an extension).
#[test]
fn a_map_prefix_with_a_dot_keeps_it() {
    let t = Tmp::new("dotprefix");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/azeta_small_ci.toml"))
        .unwrap()
        .replace("n = 60", "n = 3");
    let spec = t.spec(&text);
    for name in ["beta0.5", "beta0.7"] {
        let out = t.path(name);
        let o = run_in(&t.0, &["map", spec.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(30));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in ["beta0.5.csv", "beta0.5.png", "beta0.7.csv", "beta0.7.png"] {
        assert!(t.path(f).is_file(), "{f} missing");
    }
    assert!(!t.path("beta0.csv").exists() && !t.path("beta0.png").exists());
}

#[test]
fn a_map_partial_with_a_deleted_line_is_refused_on_resume() {
    let t = Tmp::new("partial");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/azeta_small_ci.toml"))
        .unwrap()
        .replace("n = 60", "n = 4");
    let spec = t.spec(&text);
    let out = t.path("o");
    let args = ["map", spec.to_str().unwrap(), "--out", out.to_str().unwrap()];
    assert!(run_in(&t.0, &args, Duration::from_secs(30)).status.success());
    // a killed run's partial, with its spec marker, but one middle row deleted
    let csv = std::fs::read_to_string(t.path("o.csv")).unwrap();
    let mut lines: Vec<&str> = csv.lines().collect();
    lines.remove(5);
    std::fs::write(t.path("o.csv.partial"), lines.join("\n") + "\n").unwrap();
    let m: shallowbox::map::raster::MapSpec = shallowbox::spec_file::read_spec(&spec).unwrap();
    std::fs::write(t.path("o.spec.toml.partial"), toml::to_string(&m).unwrap()).unwrap();
    std::fs::remove_file(t.path("o.csv")).unwrap();
    refused(&t.0, &args, &["o.csv.partial", "corrupt at line 6", "--fresh"]);
    let mut fresh = args.to_vec();
    fresh.push("--fresh");
    assert!(run_in(&t.0, &fresh, Duration::from_secs(30)).status.success());
    assert_eq!(std::fs::read_to_string(t.path("o.csv")).unwrap(), csv);
}

/// A killed run's partial of a 4 × 4 CI-map copy, with its spec marker; the finished CSV
/// for comparison.
fn map_partial(t: &Tmp) -> (Vec<String>, String, String) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/azeta_small_ci.toml"))
        .unwrap()
        .replace("n = 60", "n = 4");
    let spec = t.spec(&text);
    let out = t.path("o");
    let args = vec!["map".to_string(), spec.display().to_string(), "--out".to_string(), out.display().to_string()];
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    assert!(run_in(&t.0, &a, Duration::from_secs(30)).status.success());
    let csv = std::fs::read_to_string(t.path("o.csv")).unwrap();
    let m: shallowbox::map::raster::MapSpec = shallowbox::spec_file::read_spec(&spec).unwrap();
    let marker = toml::to_string(&m).unwrap();
    std::fs::write(t.path("o.spec.toml.partial"), &marker).unwrap();
    std::fs::remove_file(t.path("o.csv")).unwrap();
    (args, csv, marker)
}

#[test]
fn a_map_partial_with_edited_values_is_refused_on_resume() {
    let t = Tmp::new("partial_values");
    let (args, csv, _) = map_partial(&t);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|&c| c == name).unwrap();
    // (column, new value, the refusal's words); row 3 of the CSV is line 4
    let edits = [
        ("lyapunov", "NaN".to_string(), "column `lyapunov` is `NaN`"),
        ("lyapunov_se", "inf".to_string(), "column `lyapunov_se` is `inf`"),
        ("top_v_out", "1;x".to_string(), "column `top_v_out` is `1;x`"),
        ("regimes", "nowhere:1".to_string(), "column `regimes`"),
        ("regimes", "chaotic:1.5".to_string(), "column `regimes`"),
    ];
    for (name, value, words) in edits {
        let mut lines: Vec<String> = csv.lines().map(String::from).collect();
        let mut cols: Vec<String> = lines[3].split(',').map(String::from).collect();
        cols[col(name)] = value.clone();
        lines[3] = cols.join(",");
        std::fs::write(t.path("o.csv.partial"), lines.join("\n") + "\n").unwrap();
        refused(&t.0, &a, &["o.csv.partial", "corrupt at line 4", words, "--fresh"]);
    }
    // the dominant regime must be the first listed
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let mut cols: Vec<String> = lines[3].split(',').map(String::from).collect();
    let other = if cols[col("dominant")] == "stuck" { "idle" } else { "stuck" };
    cols[col("dominant")] = other.to_string();
    lines[3] = cols.join(",");
    std::fs::write(t.path("o.csv.partial"), lines.join("\n") + "\n").unwrap();
    refused(&t.0, &a, &["corrupt at line 4", "column `regimes`"]);
    // basins are k/ics for whole k, summing to one, the largest first
    for regimes in ["chaotic:0.75;both_T:0.75", "chaotic:0.7;both_T:0.3", "chaotic:0.25;both_T:0.75"] {
        let mut lines: Vec<String> = csv.lines().map(String::from).collect();
        let mut cols: Vec<String> = lines[3].split(',').map(String::from).collect();
        cols[col("dominant")] = "chaotic".into();
        cols[col("regimes")] = regimes.into();
        cols[col("attractors")] = "2".into();
        cols[col("period")] = String::new();
        cols[col("impacts_per_cycle")] = String::new();
        lines[3] = cols.join(",");
        std::fs::write(t.path("o.csv.partial"), lines.join("\n") + "\n").unwrap();
        refused(&t.0, &a, &["corrupt at line 4", &format!("column `regimes` is `{regimes}`")]);
    }
    // a period exactly on the rows of a periodic regime
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let mut cols: Vec<String> = lines[3].split(',').map(String::from).collect();
    let periodic = !cols[col("period")].is_empty();
    cols[col("period")] = if periodic { String::new() } else { "7".into() };
    lines[3] = cols.join(",");
    std::fs::write(t.path("o.csv.partial"), lines.join("\n") + "\n").unwrap();
    refused(&t.0, &a, &["corrupt at line 4", "column `period` is", &format!("for a {} row", cols[col("dominant")])]);
    // a partial converted to \r\n line endings would resume into a CSV of mixed endings
    std::fs::write(t.path("o.csv.partial"), csv.replace('\n', "\r\n")).unwrap();
    refused(&t.0, &a, &["o.csv.partial", "line ending at line 1", "--fresh"]);
    std::fs::write(t.path("o.csv.partial"), &csv).unwrap();
    assert!(run_in(&t.0, &a, Duration::from_secs(30)).status.success());
    assert_eq!(std::fs::read_to_string(t.path("o.csv")).unwrap(), csv);
}

/// The sawtooth has no box period: its periodic pixels have impacts per cycle but no period,
/// and a killed sawtooth map resumes to the bytes of an unbroken run.
#[test]
fn a_sawtooth_map_partial_resumes() {
    let t = Tmp::new("partial_sawtooth");
    let text = "title = \"sawtooth\"\nics = 2\n[x]\nparam = \"rn\"\nmin = 0.5\nmax = 0.9\nn = 4\n\
                [y]\nparam = \"height\"\nmin = 1.3\nmax = 1.9\nn = 3\n\
                [fixed]\nprofile = \"sawtooth\"\nv0_wall = 1.0\ngravity = 0.0\n";
    let spec = t.spec(text);
    let out = t.path("o");
    let a = ["map", spec.to_str().unwrap(), "--out", out.to_str().unwrap()];
    assert!(run_in(&t.0, &a, Duration::from_secs(30)).status.success());
    let csv = std::fs::read_to_string(t.path("o.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|&c| c == name).unwrap();
    for l in csv.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        assert_eq!((c[col("dominant")], c[col("period")], c[col("impacts_per_cycle")]), ("periodic", "", "2"), "{l}");
    }
    let m: shallowbox::map::raster::MapSpec = shallowbox::spec_file::read_spec(&spec).unwrap();
    std::fs::write(t.path("o.spec.toml.partial"), toml::to_string(&m).unwrap()).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    std::fs::write(t.path("o.csv.partial"), lines[..6].join("\n") + "\n").unwrap();
    std::fs::remove_file(t.path("o.csv")).unwrap();
    let o = run_in(&t.0, &a, Duration::from_secs(30));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(t.path("o.csv")).unwrap(), csv);
}

#[test]
fn a_map_partial_cut_inside_its_header_is_started_again() {
    let t = Tmp::new("partial_header");
    let (args, csv, marker) = map_partial(&t);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let header = csv.lines().next().unwrap();
    for cut in ["", &header[..10]] {
        std::fs::write(t.path("o.spec.toml.partial"), &marker).unwrap();
        std::fs::write(t.path("o.csv.partial"), cut).unwrap();
        assert!(run_in(&t.0, &a, Duration::from_secs(30)).status.success());
        assert_eq!(std::fs::read_to_string(t.path("o.csv")).unwrap(), csv, "partial {cut:?}");
        std::fs::remove_file(t.path("o.csv")).unwrap();
    }
}

#[test]
fn merge_refuses_shards_of_another_seed_and_cut_rows() {
    let t = Tmp::new("merge");
    let base = tiny_sweep(&t.0);
    let spec = t.spec(&base);
    let s = spec.to_str().unwrap();
    for k in 0..2 {
        let sh = format!("{k}/2");
        let o = run_in(&t.0, &["sweep", s, "--quiet", "--shard", &sh], Duration::from_secs(60));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let other = t.path("other.toml");
    std::fs::write(&other, base.replace("seed = 6", "seed = 7")).unwrap();
    let o = run_in(
        &t.0,
        &["sweep", other.to_str().unwrap(), "--quiet", "--shard", "1/2", "--out", "seed7.csv"],
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s0 = t.path("sw.shard-0-of-2.csv");
    let s1 = t.path("sw.shard-1-of-2.csv");
    let ok = run_in(
        &t.0,
        &["merge", s0.to_str().unwrap(), s1.to_str().unwrap(), "--out", "m.csv", "--spec", s],
        Duration::from_secs(30),
    );
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    refused(
        &t.0,
        &["merge", s0.to_str().unwrap(), "seed7.csv", "--out", "m2.csv", "--spec", s],
        &["seed7.csv", "another seed"],
    );
    // a row cut mid-field
    let text = std::fs::read_to_string(&s1).unwrap();
    std::fs::write(t.path("cut.csv"), &text[..text.len() - 7]).unwrap();
    refused(&t.0, &["merge", s0.to_str().unwrap(), "cut.csv", "--out", "m3.csv", "--spec", s], &["cut.csv", "cut"]);
    assert!(!t.path("m2.csv").exists() && !t.path("m3.csv").exists());
}

#[test]
fn a_second_run_on_the_same_output_is_refused_at_once() {
    let t = Tmp::new("lock");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/azeta_small_ci.toml"))
        .unwrap()
        .replacen("n = 60", "n = 300", 1);
    let spec = t.spec(&text);
    let out = t.path("o");
    let args = ["map", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1"];
    let mut first = Command::new(BIN).args(args).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while !t.path("o.csv.lock").exists() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(2));
    }
    if first.try_wait().unwrap().is_none() {
        refused(&t.0, &args, &["another run is writing this output"]);
    } else {
        eprintln!("the first map finished before the second started; nothing to check");
    }
    first.kill().unwrap();
    first.wait().unwrap();
}

#[test]
fn a_map_partial_of_a_changed_spec_is_refused_naming_the_key() {
    let t = Tmp::new("changed");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/azeta_small_ci.toml"))
        .unwrap()
        .replace("n = 60", "n = 4");
    let spec = t.spec(&text);
    let m: shallowbox::map::raster::MapSpec = shallowbox::spec_file::read_spec(&spec).unwrap();
    // a killed run's partial (header only) and its spec marker
    std::fs::write(t.path("o.spec.toml.partial"), toml::to_string(&m).unwrap()).unwrap();
    // the header of the committed map of this spec
    let committed =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/results/maps/azeta_small_ci.csv")).unwrap();
    let header = committed.lines().next().unwrap();
    std::fs::write(t.path("o.csv.partial"), format!("{header}\n")).unwrap();
    // comments and whitespace are no change: the run resumes
    let spec2 = t.path("same.toml");
    std::fs::write(&spec2, format!("# a comment\n\n{}", text.replace("\n", "   \n\n"))).unwrap();
    let out = t.path("o");
    let o = run_in(&t.0, &["map", spec2.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(30));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a changed key is named
    std::fs::write(t.path("o.spec.toml.partial"), toml::to_string(&m).unwrap()).unwrap();
    std::fs::write(t.path("o.csv.partial"), format!("{header}\n")).unwrap();
    let spec3 = t.path("changed.toml");
    std::fs::write(&spec3, text.replace("ics = 4", "ics = 3")).unwrap();
    refused(&t.0, &["map", spec3.to_str().unwrap(), "--out", out.to_str().unwrap()], &["another `ics`", "--fresh"]);
}

/// The Fig. 5 β = 0.1 scene cut to a 12σ box and 3 periods (1 of warm-up), N = 410 left as is.
fn short_fig5_scene() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/fig5_beta01.toml"))
        .unwrap()
        .replace("periods = 10000.0", "periods = 3.0")
        .replace("warmup = 2000.0", "warmup = 1.0")
        .replace("lx = 90.01", "lx = 12.0")
}

/// A scene read from a pipe is read once: `edmd /dev/stdin` runs it (the scene was read twice,
/// the second time empty: "missing field `box`").
#[test]
fn edmd_reads_its_scene_from_a_pipe() {
    use std::io::Write;
    let t = Tmp::new("edmd-pipe");
    let scene = short_fig5_scene().replace("n = 410", "n = 40");
    let file = t.spec(&scene);
    let mut c = Command::new(BIN)
        .current_dir(&t.0)
        .args(["edmd", "/dev/stdin", "--out", "piped", "--quiet"])
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    c.stdin.take().unwrap().write_all(scene.as_bytes()).unwrap();
    let o = c.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_in(&t.0, &["edmd", file.to_str().unwrap(), "--out", "filed", "--quiet"], Duration::from_secs(30));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["timeseries.csv", "profile.csv"] {
        assert_eq!(std::fs::read(t.path("piped").join(f)).unwrap(), std::fs::read(t.path("filed").join(f)).unwrap());
    }
}

#[test]
fn edmd_without_resume_never_overwrites_a_run() {
    let t = Tmp::new("edmd-over");
    let base = short_fig5_scene().replace("n = 410", "n = 40");
    let spec = t.spec(&base);
    let out = t.path("out");
    let args = ["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    assert!(run_in(&t.0, &args, Duration::from_secs(30)).status.success());
    let before = std::fs::read(out.join("summary.json")).unwrap();
    refused(&t.0, &args, &["holds a run", "--resume", "--fresh"]);
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    // --resume of a finished run changes nothing (its summary keeps the run's timings)
    let mut resume = args.to_vec();
    resume.push("--resume");
    let o = run_in(&t.0, &resume, Duration::from_secs(30));
    assert!(o.status.success() && String::from_utf8_lossy(&o.stderr).contains("nothing to resume"));
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    // a finished run is held to its scene as an unfinished one: another seed or warm-up, or
    // fewer periods, are refused by name, and the run is left as it is
    let changed = [
        (base.replace("warmup = 1.0", "warmup = 1.5"), vec!["run.warmup", "the scene changed"]),
        (base.replace("seed = ", "seed = 1"), vec!["grains.seed", "the scene changed"]),
        (
            base.replace("periods = 3.0", "periods = 2.0"),
            vec!["run.periods: 2: the run in", "is already at sample 3 (t = 3 T)", "extended, not shortened"],
        ),
    ];
    for (text, words) in changed {
        std::fs::write(&spec, text).unwrap();
        refused(&t.0, &resume, &words);
        assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    }
    std::fs::write(&spec, &base).unwrap();
    let mut fresh = args.to_vec();
    fresh.push("--fresh");
    assert!(run_in(&t.0, &fresh, Duration::from_secs(30)).status.success());
    assert!(!t.path("out.lock").exists());
    // --fresh leaves nothing of the run before it: a shorter run keeps no top view or frame of
    // the longer one's last sample, and files of the user's own stay
    assert!(out.join("top_000003.png").exists() && out.join("xyz/frame_000003.xyz").exists());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("top_3.png"), "mine").unwrap();
    std::fs::write(&spec, base.replace("periods = 3.0", "periods = 2.0")).unwrap();
    assert!(run_in(&t.0, &fresh, Duration::from_secs(30)).status.success());
    assert!(!out.join("top_000003.png").exists() && !out.join("xyz/frame_000003.xyz").exists());
    assert!(out.join("top_000002.png").exists() && out.join("xyz/frame_000002.xyz").exists());
    assert!(out.join("notes.txt").exists() && out.join("top_3.png").exists());
}

/// summary.json marks a finished run and only that: a run interrupted after it went on (an
/// extension to more periods, a start over with another scene) is resumed to its end, the same
/// bytes as an unbroken run, and a finished run's corrupt checkpoint is refused, never taken
/// for "nothing to resume". Interruptions are the library's `stop_after`, which leaves the
/// files a kill after that sample leaves.
#[test]
fn an_interrupted_run_is_never_taken_for_a_finished_one() {
    use shallowbox::edmd::run::{run_scene, RunOpts};
    let t = Tmp::new("edmd-unfinished");
    let base =
        short_fig5_scene().replace("checkpoint_every = 500", "checkpoint_every = 1").replace("n = 410", "n = 40");
    let long = base.replace("periods = 3.0", "periods = 6.0");
    let reseeded = base.replace("seed = 1", "seed = 2");
    let spec = t.spec(&base);
    let s = spec.to_str().unwrap();
    let cli = |out: &str, extra: &[&str]| {
        let mut a = vec!["edmd", s, "--out", out, "--quiet"];
        a.extend_from_slice(extra);
        run_in(&t.0, &a, Duration::from_secs(60))
    };
    let stop = |out: &str, resume: bool| {
        let o = RunOpts { out: t.path(out), resume, progress: false, stop_after: Some(2) };
        assert!(!run_scene(&spec, &o).unwrap().finished);
        assert!(!t.path(out).join("summary.json").exists(), "{out}: a summary beside an unfinished run");
    };
    let read = |out: &str, f: &str| std::fs::read(t.path(out).join(f)).unwrap();
    let same_run = |a: &str, b: &str| {
        // every file of the unbroken run (an extended run also keeps the shorter run's last top view)
        for f in files_in(&t.path(b)).iter().filter(|f| f.as_str() != "summary.json" && f.as_str() != "xyz") {
            assert!(read(a, f) == read(b, f), "{f} of {a} differs from {b}");
        }
    };
    // references: unbroken runs of the longer and of the reseeded scene
    std::fs::write(&spec, &long).unwrap();
    assert!(cli("ref_long", &[]).status.success());
    std::fs::write(&spec, &reseeded).unwrap();
    assert!(cli("ref_seed", &[]).status.success());
    // a finished run extended, interrupted, resumed
    std::fs::write(&spec, &base).unwrap();
    assert!(cli("ext", &[]).status.success());
    std::fs::write(&spec, &long).unwrap();
    stop("ext", true);
    let o = cli("ext", &["--resume"]);
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("nothing to resume"));
    same_run("ext", "ref_long");
    // a finished run started over with another seed, interrupted, resumed
    std::fs::write(&spec, &base).unwrap();
    assert!(cli("fresh", &[]).status.success());
    std::fs::write(&spec, &reseeded).unwrap();
    stop("fresh", false);
    assert!(cli("fresh", &["--resume"]).status.success());
    same_run("fresh", "ref_seed");
    // a finished run's checkpoint with one byte changed: refused, whether extended or not
    std::fs::write(&spec, &base).unwrap();
    assert!(cli("bad", &[]).status.success());
    let ck = t.path("bad").join("checkpoint.bin");
    let mut b = std::fs::read(&ck).unwrap();
    let mid = b.len() / 2;
    b[mid] ^= 0x40;
    std::fs::write(&ck, b).unwrap();
    refused(&t.0, &["edmd", s, "--out", "bad", "--quiet", "--resume"], &["checkpoint", "corrupt"]);
    std::fs::write(&spec, &long).unwrap();
    refused(&t.0, &["edmd", s, "--out", "bad", "--quiet", "--resume"], &["checkpoint", "corrupt"]);
}

/// Measures with nothing to measure are undefined, written as empty fields (CSV) and null
/// (JSON), never 0 or NaN: in a 12σ box the 9σ strips fit once, and one grain has no first
/// density mode. A strip width that fits fewer than two strips is refused for the contrast.
#[test]
fn undefined_measures_are_empty_not_zero() {
    let t = Tmp::new("undefined");
    let base = short_fig5_scene();
    for (n, a1_defined) in [(1usize, false), (30, true)] {
        let spec = t.spec(&base.replace("n = 410", &format!("n = {n}")));
        let out = t.path(&format!("out{n}"));
        let o = run_in(
            &t.0,
            &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
            Duration::from_secs(30),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
        let mut lines = ts.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 4, "{ts}");
        for r in &rows {
            assert_eq!(r.len(), head.len(), "{ts}");
            assert_eq!(r[col("c_w9")], "", "{ts}");
            for w in ["contrast", "c_w1", "c_w2", "c_w4.65"] {
                assert!(r[col(w)].parse::<f64>().is_ok_and(f64::is_finite), "{w}: {ts}");
            }
            assert_eq!(!r[col("a1_sq")].is_empty(), a1_defined, "{ts}");
        }
        let js: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert!(js["mean_contrast_by_strip_width"]["c_w9"].is_null(), "{js}");
        assert!(js["mean_contrast_by_strip_width"]["c_w2"].is_f64(), "{js}");
        assert_eq!(js["a1"].is_f64(), a1_defined, "{js}");
        assert_eq!(js["a1"].is_null(), !a1_defined, "{js}");
        for f in ["timeseries.csv", "summary.json", "profile.csv"] {
            let text = std::fs::read_to_string(out.join(f)).unwrap();
            assert!(!text.contains("NaN") && !text.contains("inf"), "{f}: {text}");
        }
    }
    let spec = t.spec(&base.replace("n = 410", "n = 30").replace("strip_width = 1.0", "strip_width = 9.0"));
    let out = t.path("wide");
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
        &["run.strip_width", "[0.001, 8]", "two strips"],
    );
    // strips far finer than a grain are refused as well
    let spec = t.spec(&base.replace("n = 410", "n = 30").replace("strip_width = 1.0", "strip_width = 1e-6"));
    let out = t.path("fine");
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
        &["run.strip_width = 1e-6", "[0.001, 8]", "a thousandth of a grain"],
    );
}

/// A sweep over a box where a strip width fits once writes that contrast empty, and its CSV
/// is read back as valid by a resumed run and by --plot-only.
#[test]
fn a_sweep_with_an_undefined_strip_contrast_reads_back() {
    let t = Tmp::new("sweep-undefined");
    let text = tiny_sweep(&t.0).replace("lx = 90.0", "lx = 12.0").replace("n = 80\n", "n = 12\n");
    let spec = t.spec(&text);
    let o = run_in(&t.0, &["sweep", spec.to_str().unwrap(), "--quiet"], Duration::from_secs(60));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(t.path("sw.csv")).unwrap();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let (i9, i2) = (head.iter().position(|h| *h == "c_w9").unwrap(), head.iter().position(|h| *h == "c_w2").unwrap());
    for l in csv.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!((f[i9], f[i9 + 1]), ("", ""), "{csv}");
        assert!(f[i2].parse::<f64>().is_ok_and(f64::is_finite), "{csv}");
    }
    for extra in [&[][..], &["--plot-only"][..]] {
        let mut args = vec!["sweep", spec.to_str().unwrap(), "--quiet"];
        args.extend_from_slice(extra);
        let o = run_in(&t.0, &args, Duration::from_secs(60));
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read_to_string(t.path("sw.csv")).unwrap(), csv);
}

/// A map's partial rows are sealed batch by batch (`NAME.partial.seal`): after a run stopped
/// (as by a kill) after its first batch, a changed digit in a sealed row is refused by its
/// checksum, while rows after the last seal (a kill between the rows and their seal) or a file
/// cut inside a batch lose only what follows the last sealed length, and the map comes out the
/// unbroken run's bytes.
#[test]
fn sealed_map_rows_refuse_changes_and_recover_cuts() {
    use shallowbox::map::raster::{run_map, MapSpec};
    let t = Tmp::new("sealed");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/azeta_small_ci.toml")).unwrap();
    let spec_path = t.spec(&text);
    let spec: MapSpec = shallowbox::spec_file::read_spec(&spec_path).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let run = |prefix: &str, fresh: bool, stop: Option<usize>| {
        pool.install(|| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run_map(&spec, &t.path(prefix), fresh, &|done, total| {
                    if stop.is_some_and(|s| done >= s && done < total) {
                        panic!("stopped after {done} pixels");
                    }
                })
            }))
        })
    };
    assert!(run("ref", true, None).unwrap().is_ok());
    let reference = std::fs::read(t.path("ref.csv")).unwrap();
    assert!(run("k", true, Some(1)).is_err(), "the run was to stop after its first batch");
    let (partial, seal) = (t.path("k.csv.partial"), t.path("k.csv.partial.seal"));
    let saved = std::fs::read(&partial).unwrap();
    let marks = std::fs::read_to_string(&seal).unwrap();
    let marker = std::fs::read(t.path("k.spec.toml.partial")).unwrap();
    assert_eq!(marks.lines().count(), 2, "header and first batch sealed: {marks}");
    let restore = |rows: &[u8]| {
        std::fs::write(&partial, rows).unwrap();
        std::fs::write(&seal, &marks).unwrap();
        std::fs::write(t.path("k.spec.toml.partial"), &marker).unwrap();
    };
    // one digit of the last sealed row changed
    let mut flipped = saved.clone();
    let at = flipped.len() - 2 - flipped.iter().rev().skip(1).position(|b| b.is_ascii_digit()).unwrap();
    flipped[at] = if flipped[at] == b'7' { b'3' } else { b'7' };
    restore(&flipped);
    let e = run("k", false, None).unwrap().unwrap_err().to_string();
    assert!(e.contains("k.csv.partial") && e.contains("checksum mismatch") && e.contains("--fresh"), "{e}");
    // rows after the last seal line, and a file cut inside the sealed batch
    let mut longer = saved.clone();
    longer.extend_from_slice(b"0.2,1.3,99,4,chaotic,chaotic:1,1,,,1.0\n0.2,1.4");
    let cut = saved[..saved.len() * 2 / 3].to_vec();
    for rows in [longer, cut] {
        restore(&rows);
        if let Err(e) = run("k", false, None).unwrap() {
            panic!("{e}");
        }
        assert!(std::fs::read(t.path("k.csv")).unwrap() == reference, "resumed map differs from the unbroken one");
        assert!(!seal.exists() && !partial.exists());
    }
}

/// Flag values that start with a minus sign in any float form are values, not flags; a value
/// that is not a finite number is told the real range (or that it must be finite); an error
/// names the flag or key the user gave, with the values involved.
#[test]
fn errors_name_what_the_user_gave() {
    let t = Tmp::new("names");
    let orbit = |extra: &[&str]| {
        let mut a = vec!["orbit", "--amp", "0.3", "--omega", "8", "--impacts", "2"];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    for v in [["--z0", "-1e-3"], ["--z0", "-.1"], ["--v0", "-1e-3"], ["--v0", "-.5"]] {
        let a = orbit(&v);
        let o = run_in(&t.0, &args(&a), Duration::from_secs(10));
        assert!(o.status.success(), "{v:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 3, "{v:?}");
    }
    let a = orbit(&["--z0", "nan"]);
    refused(&t.0, &args(&a), &["--z0 = NaN", "[-0.41, 0.41]"]);
    let a = orbit(&["--v0", "-inf"]);
    refused(&t.0, &args(&a), &["--v0 = -inf", "[-10000, 10000]"]);
    let a = orbit(&["--profile", "sine", "--beta", "0.5"]);
    refused(&t.0, &args(&a), &["--beta", "parabolic profile only"]);
    refused(
        &t.0,
        &["orbit", "--profile", "sawtooth", "--gamma", "3", "--zeta", "1"],
        &["error: --gamma:", "--v0-wall"],
    );
    // a map spec: a non-finite axis end, and the classification's limits in order
    let map = |y_max: &str, extra: &str, needles: &[&str]| {
        let spec = t.spec(&format!(
            "x = {{ param = \"amp\", min = 0.01, max = 0.3, n = 4 }}\ny = {{ param = \"zeta\", min = 1, max = {y_max}, n = 4 }}\nfixed = {{ profile = \"sine\", height = 1.8 }}\n{extra}"
        ));
        refused(&t.0, &["map", spec.to_str().unwrap(), "--out", t.path("m").to_str().unwrap()], needles);
    };
    map("nan", "", &["y.max = NaN", "finite numbers"]);
    map("3", "[classify]\nwarmup = 100000\n", &["classify.warmup: 100000 is more than classify.probe = 1000"]);
    map("3", "[classify]\ntol = 1e300\n", &["classify.tol = 1e300 is"]);
    // a missing top-level table belongs to no key or line
    let spec = t.spec("[grains]\nn = 3\n");
    refused(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", t.path("e").to_str().unwrap()],
        &["spec.toml: missing field `box`"],
    );
}

/// Curves and cases name their CSV rows: two with one label are refused.
#[test]
fn duplicate_curve_and_case_labels_are_refused() {
    let t = Tmp::new("labels");
    // the committed spec `file` with label `from` renamed `to`, run by `command`
    let duplicated = |command: &str, file: &str, from: &str, to: &str, expect: &[&str]| {
        let text = std::fs::read_to_string(format!("{}/maps/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap();
        let (from, to) = (format!("label = \"{from}\""), format!("label = \"{to}\""));
        assert!(text.contains(&from));
        let spec = t.spec(&text.replace(&from, &to));
        refused(&t.0, &[command, spec.to_str().unwrap(), "--out", t.path(command).to_str().unwrap()], expect);
    };
    duplicated("bifurcation", "fig2_left.toml", "sine", "parabolic β = ½", &["curves[1].label", "also curves[0]'s"]);
    duplicated("trace", "fig3_traces.toml", "β = 0.3", "β = 0.1", &["cases[2].label", "also cases[1]'s"]);
}

fn args(a: &[String]) -> Vec<&str> {
    a.iter().map(|s| s.as_str()).collect()
}

/// `edmd --resume` where there is nothing to resume runs from the start, and says so.
#[test]
fn resume_without_a_checkpoint_says_it_starts_over() {
    let t = Tmp::new("resume0");
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/fig5_beta01.toml")).unwrap();
    assert!(base.contains("periods = 10000.0\nwarmup = 2000.0"));
    let spec = t.spec(&base.replace("periods = 10000.0\nwarmup = 2000.0", "periods = 1.0\nwarmup = 0.0"));
    let out = t.path("out");
    let o = run_in(
        &t.0,
        &["edmd", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"],
        Duration::from_secs(60),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("no checkpoint to resume; the run starts from t = 0"), "{err}");
    assert!(out.join("summary.json").exists());
}
/// The two shards of `tiny_sweep` in `t` (sw.shard-K-of-2.csv) and the spec's path.
fn tiny_shards(t: &Tmp) -> (String, [String; 2]) {
    let spec = t.spec(&tiny_sweep(&t.0));
    let s = spec.to_str().unwrap().to_string();
    for k in 0..2 {
        let o = run_in(&t.0, &["sweep", &s, "--quiet", "--shard", &format!("{k}/2")], Duration::from_secs(60));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    (s, ["sw.shard-0-of-2.csv".to_string(), "sw.shard-1-of-2.csv".to_string()])
}

fn is_link(p: &Path) -> bool {
    std::fs::symlink_metadata(p).unwrap().file_type().is_symlink()
}

#[test]
fn merge_out_follows_links_and_streams_into_fifos_and_devices() {
    use std::os::unix::fs::{symlink, FileTypeExt};
    let t = Tmp::new("merge_stream");
    let (spec, [s0, s1]) = tiny_shards(&t);
    let merge = |out: &str, extra: &[&str]| {
        run_in(&t.0, &[&["merge", s0.as_str(), s1.as_str(), "--out", out], extra].concat(), Duration::from_secs(30))
    };
    let ok = |o: &Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ok(&merge("ref.csv", &[]));
    let want = std::fs::read_to_string(t.path("ref.csv")).unwrap();
    let want_timing = std::fs::read_to_string(t.path("ref.timing.csv")).unwrap();
    std::fs::create_dir(t.path("lk")).unwrap();
    // a link to a file: the file is replaced, the link stays; the sidecar sits beside the link
    std::fs::write(t.path("lk/real.csv"), "old\n").unwrap();
    symlink("real.csv", t.path("lk/lfile")).unwrap();
    ok(&merge("lk/lfile", &[]));
    assert!(is_link(&t.path("lk/lfile")), "the link was replaced");
    assert_eq!(std::fs::read_to_string(t.path("lk/real.csv")).unwrap(), want);
    assert_eq!(std::fs::read_to_string(t.path("lk/lfile.timing.csv")).unwrap(), want_timing);
    // a dangling link: its target is created
    symlink("new.csv", t.path("lk/dangling")).unwrap();
    ok(&merge("lk/dangling", &[]));
    assert!(is_link(&t.path("lk/dangling")));
    assert_eq!(std::fs::read_to_string(t.path("lk/new.csv")).unwrap(), want);
    // one into directories not made yet: they are made, as for a plain path
    symlink("sub/dir/new.csv", t.path("lk/deep")).unwrap();
    ok(&merge("lk/deep", &[]));
    assert!(is_link(&t.path("lk/deep")));
    assert_eq!(std::fs::read_to_string(t.path("lk/sub/dir/new.csv")).unwrap(), want);
    std::fs::remove_dir_all(t.path("lk/sub")).unwrap();
    std::fs::remove_file(t.path("lk/deep")).unwrap();
    std::fs::remove_file(t.path("lk/deep.timing.csv")).unwrap();
    // a FIFO gets the CSV and stays a FIFO; a stream has no timing sidecar
    let fifo = t.path("lk/fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let f = fifo.clone();
        std::thread::spawn(move || {
            let mut s = String::new();
            std::fs::File::open(&f).unwrap().read_to_string(&mut s).unwrap();
            s
        })
    };
    let o = merge("lk/fifo", &[]);
    ok(&o);
    assert_eq!(reader.join().unwrap(), want);
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO was replaced");
    assert!(String::from_utf8_lossy(&o.stderr).contains("no timing sidecar: --out is a stream"));
    // stdout and a device, each through a link: streamed into, the link kept
    symlink("/proc/self/fd/1", t.path("lk/so")).unwrap();
    symlink("/dev/null", t.path("lk/null")).unwrap();
    let o = merge("lk/so", &[]);
    ok(&o);
    assert_eq!(String::from_utf8_lossy(&o.stdout), want);
    ok(&merge("lk/null", &[]));
    // with --spec the figures are drawn from the rows streamed out
    let o = merge("lk/so", &["--spec", &spec]);
    ok(&o);
    assert_eq!(String::from_utf8_lossy(&o.stdout), want);
    assert!(t.path("fig/fig6_contrast_map.png").exists());
    assert!(is_link(&t.path("lk/so")) && is_link(&t.path("lk/null")), "a link was replaced");
    assert_eq!(
        files_in(&t.path("lk")),
        ["dangling", "dangling.timing.csv", "fifo", "lfile", "lfile.timing.csv", "new.csv", "null", "real.csv", "so"],
        "a sidecar or temporary beside a stream"
    );
}

#[test]
fn a_sweep_out_that_is_a_stream_is_refused_and_a_dangling_link_followed() {
    use std::os::unix::fs::symlink;
    let t = Tmp::new("sweep_stream");
    let spec = t.spec(&tiny_sweep(&t.0));
    let s = spec.to_str().unwrap();
    std::fs::create_dir(t.path("lk")).unwrap();
    assert!(Command::new("mkfifo").arg(t.path("lk/fifo")).status().unwrap().success());
    symlink("/dev/null", t.path("lk/null")).unwrap();
    symlink("/proc/self/fd/1", t.path("lk/so")).unwrap();
    for out in ["lk/fifo", "lk/null", "lk/so"] {
        for extra in [&[][..], &["--plot-only"], &["--check"], &["--print-out"]] {
            let args = [&["sweep", s, "--quiet", "--out", out], extra].concat();
            refused(&t.0, &args, &["--out", out, "a sweep resumes from its CSV", "regular file"]);
        }
    }
    assert_eq!(files_in(&t.path("lk")), ["fifo", "null", "so"]);
    assert!(is_link(&t.path("lk/null")) && is_link(&t.path("lk/so")));
    // a dangling link is followed: its target is the CSV, and the run is complete afterwards
    symlink("real.csv", t.path("lk/dangling.csv")).unwrap();
    let o = run_in(&t.0, &["sweep", s, "--quiet", "--out", "lk/dangling.csv"], Duration::from_secs(60));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(is_link(&t.path("lk/dangling.csv")), "the link was replaced");
    let csv = std::fs::read_to_string(t.path("lk/real.csv")).unwrap();
    assert!(csv.starts_with("index,") && csv.lines().count() == 3, "{csv}");
    let o = run_in(&t.0, &["sweep", s, "--quiet", "--out", "lk/dangling.csv"], Duration::from_secs(60));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is complete"), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(t.path("lk/real.csv")).unwrap(), csv);
    // a dangling link into directories not made yet: they are made, as for a plain path
    symlink("sub/dir/real.csv", t.path("lk/deep.csv")).unwrap();
    let o = run_in(&t.0, &["sweep", s, "--quiet", "--out", "lk/deep.csv"], Duration::from_secs(60));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(is_link(&t.path("lk/deep.csv")));
    assert_eq!(std::fs::read_to_string(t.path("lk/sub/dir/real.csv")).unwrap(), csv);
}

/// A missing required argument is named on the one error line.
#[test]
fn missing_required_arguments_are_named() {
    let t = Tmp::new("required");
    refused(&t.0, &["merge", "a.csv"], &["required arguments were not provided: --out <OUT>"]);
    refused(&t.0, &["edmd"], &["required arguments were not provided: <SCENE>"]);
}

/// A run that stops on a stall stops at the same event whether it ran unbroken or was resumed
/// from a checkpoint on the way: each sample interval is checked on its own. Here a chain of
/// free grains collapsed at `tc = 0` grazes for ever at one instant (grain 13 "spins", in the
/// interval after the ninth of 200 samples a period); the interrupted run stopped after five
/// samples, with no regular checkpoints (no relabelling) on the way. Both write the same
/// checkpoint and the same stall line.
#[test]
fn a_resumed_run_stalls_where_the_unbroken_one_does() {
    use shallowbox::edmd::run::{run_scene, RunOpts};
    let t = Tmp::new("edmd-stall-resume");
    let spec = t.spec(
        r#"
[box]
lx = 20.0
ly = 6.0
height = 1.65
[drive]
profile = "parabolic"
beta = 0.2
omega = 3.0
gamma = 10.0
[grains]
n = 124
seed = 389
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.1
rt = -1.0
mu_s = 0.0
mu_d = 0.0
[grain_wall]
rn = 1.0
rt = 0.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 1.0
warmup = 0.0
samples_per_period = 200
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 0.0
v0 = 0.0
chatter_window = 1e-09
press_speed = 0.0
settle_speed = 0.1
"#,
    );
    let opts = |out: &str, resume: bool, stop_after: Option<u64>| RunOpts {
        out: t.path(out),
        resume,
        progress: false,
        stop_after,
    };
    // the stall line without the checkpoint's path
    let line = |e: shallowbox::Error| e.to_string().split(" (state saved in").next().unwrap().to_string();
    let whole = line(run_scene(&spec, &opts("whole", false, None)).unwrap_err());
    assert!(!run_scene(&spec, &opts("split", false, Some(5))).unwrap().finished);
    let split = line(run_scene(&spec, &opts("split", true, None)).unwrap_err());
    assert_eq!(split, whole);
    assert!(whole.contains("spins at t = 0.0466"), "{whole}");
    // at tc = 0, with the chain touching at normal speeds of round-off, the line names the
    // collapse and its remedy
    assert!(whole.contains("at tc = 0 this is the inelastic collapse of hard spheres"), "{whole}");
    assert!(whole.contains("set run.tc > 0"), "{whole}");
    let ck = |out: &str| std::fs::read(t.path(out).join("checkpoint.bin")).unwrap();
    assert!(ck("split") == ck("whole"), "the checkpoints differ");
}

/// An output named like an input (the spec file, a continuation's overlay, a scene) is refused
/// before any work, naming `--out`, and the input is left as it was: by default a bifurcation
/// writes its spec's stem, so a spec named `d.csv` would be replaced by the diagram's CSV.
#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let t = Tmp::new("out_is_input");
    let maps = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/");
    let copy = |from: &str, to: &str| {
        let p = t.path(to);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::copy(format!("{maps}{from}"), &p).unwrap();
        p
    };
    let cases: [(&str, &str, &[&str]); 6] = [
        ("fig2_left.toml", "d.csv", &["bifurcation", "d.csv"]),
        ("azeta_small_ci.toml", "q.csv", &["map", "q.csv", "--out", "q"]),
        ("fig3_traces.toml", "tr.png", &["trace", "tr.png", "--out", "tr"]),
        ("validate_beta_half.toml", "v.txt", &["validate", "v.txt", "--out", "v"]),
        ("continue_sine_fig2.toml", "cd/branch.csv", &["continue", "cd/branch.csv", "--out", "cd"]),
        ("scene_sawtooth.toml", "e/summary.json", &["edmd", "e/summary.json", "--out", "e", "--quiet"]),
    ];
    for (from, to, args) in cases {
        let p = copy(from, to);
        let before = std::fs::read(&p).unwrap();
        refused(&t.0, args, &["--out", to, "it would be overwritten"]);
        assert_eq!(std::fs::read(&p).unwrap(), before, "{to} changed");
    }
    // through an output's temporary: `x.csv.partial` is created empty when x.csv is written
    copy("fig2_left.toml", "x.csv.partial");
    refused(&t.0, &["bifurcation", "x.csv.partial", "--out", "x"], &["through x.csv.partial"]);
}

/// The diagrams, traces, validations and continuations take their CSV's lock while they write, as
/// maps do: a second run on the same output is refused at once instead of sharing (and cutting)
/// the first one's temporary files. The lock is held here by the test itself.
#[test]
fn a_second_run_on_the_same_figure_output_is_refused() {
    let t = Tmp::new("figure_lock");
    let maps = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/");
    std::fs::create_dir_all(t.path("c")).unwrap();
    for (spec, lock, out) in [
        ("fig2_left.toml", "o.csv.lock", "o"),
        ("fig3_traces.toml", "o.csv.lock", "o"),
        ("validate_beta_half.toml", "o.csv.lock", "o"),
        ("continue_sine_fig2.toml", "c/branch.csv.lock", "c"),
    ] {
        let held = std::fs::File::create(t.path(lock)).unwrap();
        held.lock().unwrap();
        let command = match spec {
            s if s.starts_with("fig2") => "bifurcation",
            s if s.starts_with("fig3") => "trace",
            s if s.starts_with("validate") => "validate",
            _ => "continue",
        };
        // run from the crate's root: the continuation's overlay names a committed spec
        let o = run_in(
            Path::new(env!("CARGO_MANIFEST_DIR")),
            &[command, &format!("{maps}{spec}"), "--out", t.path(out).to_str().unwrap()],
            Duration::from_secs(10),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{command}: {err}");
        assert!(err.contains("another run is writing this output"), "{command}: {err}");
        drop(held);
    }
}
