//! Scene files: bad ones rejected naming the key; checkpoint/resume gives the same run bit for
//! bit as an unbroken one.
use shallowbox::edmd::checkpoint;
use shallowbox::edmd::run::{run_scene, RunOpts};
use shallowbox::edmd::Scene;
use std::path::{Path, PathBuf};

const GOOD: &str = r#"
[box]
lx = 20.0
ly = 4.65
height = 1.8

[drive]
profile = "parabolic"
beta = 0.25
omega = 10.0
amp = 0.29

[grains]
n = 80
seed = 3

[grain_grain]
rn = 0.91
rt = 0.91
mu_s = 0.17
mu_d = 0.10

[grain_wall]
rn = 0.91
rt = 0.91
mu_s = 0.17
mu_d = 0.10

[run]
periods = 12.0
warmup = 2.0
samples_per_period = 2
snapshot_every = 0
xyz_every = 8
checkpoint_every = 3
animation_every = 4
strip_width = 1.0
tc = 1e-5
chatter_window = 1e-9
"#;

fn err_of(text: &str) -> String {
    Scene::from_toml(text, "scene.toml").unwrap_err().to_string()
}

#[test]
fn good_scene_parses() {
    Scene::from_toml(GOOD, "good").unwrap();
}

#[test]
fn bad_scenes_name_the_key() {
    let cases: &[(&str, &str, &str)] = &[
        ("height = 1.8", "height = 1.8\nwidth = 3.0", "width"),
        ("height = 1.8", "height = 2.2", "box.height"),
        ("height = 1.8", "height = 1.0", "box.height"),
        ("lx = 20.0", "lx = 2.0", "box.lx"),
        ("beta = 0.25", "beta = 1.5", "drive.beta"),
        ("amp = 0.29", "amp = 0.29\ngamma = 3.0", "drive.amp"),
        ("n = 80", "n = 0", "grains.n"),
        ("n = 80", "n = 5000", "grains.n"),
        ("seed = 3", "seed = 3\ncolour = 1", "colour"),
        ("mu_d = 0.10\n\n[grain_wall]", "mu_d = 0.30\n\n[grain_wall]", "grain_grain.mu_d"),
        ("[grain_wall]\nrn = 0.91", "[grain_wall]\nrn = 1.5", "grain_wall.rn"),
        ("tc = 1e-5", "tc = -1.0", "run.tc"),
        ("tc = 1e-5", "tc = 1e-5\nsettle_speed = -0.5", "run.settle_speed"),
        ("tc = 1e-5", "tc = 1e-5\nsettle_speed = 3.0", "run.settle_speed"),
        ("warmup = 2.0", "warmup = 20.0", "run.warmup"),
        ("strip_width = 1.0", "strip_width = 0.0", "run.strip_width"),
        ("[run]", "[runn]", "runn"),
    ];
    for (from, to, key) in cases {
        assert!(GOOD.contains(from), "{from}");
        let e = err_of(&GOOD.replacen(from, to, 1));
        assert!(e.contains(key), "{to:?}: error does not name {key}: {e}");
    }
    let e = err_of(&GOOD.replacen("height = 1.8", "height = 2.2", 1));
    assert!(e.contains("1σ < h < 2σ"), "{e}");
}

#[test]
fn too_many_grains_is_a_clear_error() {
    // fits the volume bound but not a non-overlapping placement
    let sc = Scene::from_toml(&GOOD.replacen("n = 80", "n = 190", 1), "s").unwrap();
    let e = match shallowbox::edmd::start(&sc) {
        Err(e) => e.to_string(),
        Ok(_) => String::new(),
    };
    assert!(e.contains("grains.n"), "{e}");
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shallowbox_edmd_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = vec![];
    for sub in [dir.to_path_buf(), dir.join("xyz")] {
        let Ok(rd) = std::fs::read_dir(&sub) else { continue };
        for e in rd {
            let p = e.unwrap().path();
            if p.is_file() {
                let name = p.strip_prefix(dir).unwrap().display().to_string();
                if name == "summary.json" {
                    continue; // holds wall-clock timings
                }
                v.push((name, std::fs::read(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}

#[test]
fn resume_is_bit_for_bit() {
    let root = tmp("resume");
    let scene = root.join("scene.toml");
    std::fs::write(&scene, GOOD).unwrap();
    let (a, b) = (root.join("a"), root.join("b"));
    let full = run_scene(&scene, &opts(&a, false, None)).unwrap();
    assert!(full.finished);
    // "killed" after 7 samples (checkpoint written there), then twice more
    let s1 = run_scene(&scene, &opts(&b, false, Some(7))).unwrap();
    assert!(!s1.finished);
    let s2 = run_scene(&scene, &opts(&b, true, Some(5))).unwrap();
    assert!(!s2.finished);
    // comments and whitespace are no change of the scene: the run resumes
    std::fs::write(&scene, format!("# the same scene, commented\n{}", GOOD.replace("[box]", "[box]   # σ units\n")))
        .unwrap();
    let s3 = run_scene(&scene, &opts(&b, true, None)).unwrap();
    assert!(s3.finished);
    assert_eq!(s3.events, full.events);
    assert_eq!(s3.mean_contrast.to_bits(), full.mean_contrast.to_bits());
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.iter().map(|f| &f.0).collect::<Vec<_>>(), fb.iter().map(|f| &f.0).collect::<Vec<_>>());
    for (x, y) in fa.iter().zip(&fb) {
        if x.0 == "checkpoint.bin" {
            // it holds the scene text, commented in b: the state after it is the same
            let state = |f: &[u8]| {
                let p = checkpoint::unseal(f, "c").unwrap().to_vec();
                let mut d = checkpoint::Dec::new(&p, "c");
                let text_len = d.bytes().unwrap().len();
                p[8 + text_len..].to_vec()
            };
            assert!(state(&x.1) == state(&y.1), "checkpoint state differs after resume");
            continue;
        }
        assert!(x.1 == y.1, "{} differs after resume", x.0);
    }
    assert!(fa.iter().any(|f| f.0 == "timeseries.csv") && fa.iter().any(|f| f.0.starts_with("xyz")));
    // the animation (its frames kept across checkpoints): samples 0, 4, …, 24
    let anim = &fa.iter().find(|f| f.0 == "animation.png").expect("animation.png").1;
    let at = anim.windows(4).position(|w| w == b"acTL").unwrap() + 4;
    assert_eq!(u32::from_be_bytes(anim[at..at + 4].try_into().unwrap()), 7);
    // a checkpoint from another scene is refused
    std::fs::write(&scene, GOOD.replacen("seed = 3", "seed = 4", 1)).unwrap();
    let e = run_scene(&scene, &opts(&b, true, None)).unwrap_err().to_string();
    assert!(e.starts_with("grains.seed") && e.contains("scene changed"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

/// Run options: no progress bar; `stop` stops (as if killed) after that many samples.
fn opts(out: &Path, resume: bool, stop: Option<u64>) -> RunOpts {
    RunOpts { out: out.to_path_buf(), resume, progress: false, stop_after: stop }
}

/// A finished run extended with more periods is the longer run bit for bit; no other change
/// (comments aside) is taken, and a run is never shortened.
#[test]
fn a_finished_run_extends_to_the_longer_run() {
    let root = tmp("extend");
    // an animation frame every 5 samples: the 12-period run's last, sample 24, takes one only
    // for being the last
    let good = GOOD.replacen("animation_every = 4", "animation_every = 5", 1);
    let long = good.replacen("periods = 12.0", "periods = 20.0", 1);
    let (s12, s20) = (root.join("s12.toml"), root.join("s20.toml"));
    std::fs::write(&s12, &good).unwrap();
    std::fs::write(&s20, format!("# the same scene, run longer\n{long}")).unwrap();
    let (a, b) = (root.join("a"), root.join("b"));
    let full = run_scene(&s20, &opts(&a, false, None)).unwrap();
    assert!(run_scene(&s12, &opts(&b, false, None)).unwrap().finished);
    let ext = run_scene(&s20, &opts(&b, true, None)).unwrap();
    assert!(ext.finished);
    assert_eq!(ext.events, full.events);
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    for f in ["timeseries.csv", "profile.csv", "xyz/frame_000040.xyz", "animation.png", "checkpoint.bin"] {
        assert!(read(&a, f) == read(&b, f), "{f} differs from the unbroken run");
    }
    // the extended run holds the 12-period run's last frame as well (it was reported)
    assert!(b.join("xyz/frame_000024.xyz").exists());
    let e = run_scene(&s12, &opts(&b, true, None)).unwrap_err().to_string();
    assert!(e.starts_with("run.periods") && e.contains("extended, not shortened"), "{e}");
    std::fs::write(&s12, long.replacen("tc = 1e-5", "tc = 1e-6", 1)).unwrap();
    let e = run_scene(&s12, &opts(&b, true, None)).unwrap_err().to_string();
    assert!(e.starts_with("run.tc:") && e.contains("only run.periods may change"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

/// `[grains] from` starts from a frame the EDMD wrote: the state at t = 0 is that frame exactly
/// (a zero-length run writes it back line for line), the path is relative to the scene file,
/// and a bad frame stops the run before any output.
#[test]
fn a_scene_starts_from_a_written_frame() {
    let root = tmp("from");
    let scene = root.join("scene.toml");
    std::fs::write(&scene, GOOD).unwrap();
    let a = root.join("a");
    run_scene(&scene, &opts(&a, false, None)).unwrap();
    let last = std::fs::read_to_string(a.join("xyz/frame_000024.xyz")).unwrap();
    // every sample records the contrast by strip width and the first Fourier mode: with 1σ
    // strips c_w1 is the paper's c, and a1_sq is the mode of the frame written at that sample
    let ts = std::fs::read_to_string(a.join("timeseries.csv")).unwrap();
    let head: Vec<&str> = ts.lines().next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = ts.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert!(rows.iter().all(|r| r[col("c_w1")] == r[col("contrast")]));
    let xs: Vec<f64> = last.lines().skip(2).map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap()).collect();
    // (the frame lists the grains by label, the sample sums them in the engine's order: equal
    // to the rounding of a sum of 80 unit phasors)
    let want = shallowbox::edmd::observe::mode1_sq(&xs, 20.0);
    assert!((rows[24][col("a1_sq")] - want).abs() <= 1e-14, "{} against {want}", rows[24][col("a1_sq")]);
    assert!(rows.iter().all(|r| r[col("c_w9")] <= 1.0 && r[col("c_w2")] >= 0.0));
    std::fs::create_dir_all(root.join("states")).unwrap();
    std::fs::write(root.join("states/end.xyz"), &last).unwrap();
    let sub = root.join("scenes");
    std::fs::create_dir_all(&sub).unwrap();
    let from = GOOD
        .replacen("seed = 3", "seed = 3\nfrom = \"../states/end.xyz\"", 1)
        .replacen("periods = 12.0", "periods = 0.5", 1)
        .replacen("warmup = 2.0", "warmup = 0.0", 1);
    let s2 = sub.join("from.toml");
    std::fs::write(&s2, &from).unwrap();
    let b = root.join("b");
    run_scene(&s2, &opts(&b, false, None)).unwrap();
    let back = std::fs::read_to_string(b.join("xyz/frame_000000.xyz")).unwrap();
    // the same grains line for line, with their ids (the engine relabels them in spatial
    // order, the frames keep the start's labels): all values exact but z, which passes through
    // the wall frame (z − wall offset) and back, so within a rounding error
    let grains = |s: &str| -> Vec<Vec<f64>> {
        s.lines().skip(2).map(|l| l.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect()).collect()
    };
    let (gb, gl) = (grains(&back), grains(&last));
    assert_eq!(gb.len(), 80);
    assert_eq!(gl.len(), 80);
    for (p, q) in gb.iter().zip(&gl) {
        for k in 0..11 {
            let tol = if k == 3 { 4.0 * f64::EPSILON } else { 0.0 };
            assert!((p[k] - q[k]).abs() <= tol, "column {k}: {p:?} against {q:?}");
        }
    }
    // on to 5 periods: the frame's grains move on (the scene is not the random start)
    std::fs::write(&s2, from.replacen("periods = 0.5", "periods = 5.0", 1)).unwrap();
    let c = root.join("c");
    assert!(run_scene(&s2, &opts(&c, false, None)).unwrap().events > 0);
    // a run from the frame, stopped and resumed after the frame is gone: its state is the
    // checkpoint's, so the frame is not needed (it was read again, and the resume refused)
    let e = root.join("e");
    assert!(!run_scene(&s2, &opts(&e, false, Some(4))).unwrap().finished);
    std::fs::rename(root.join("states/end.xyz"), root.join("states/moved.xyz")).unwrap();
    assert!(run_scene(&s2, &opts(&e, true, None)).unwrap().finished);
    for f in ["timeseries.csv", "profile.csv", "checkpoint.bin"] {
        assert!(std::fs::read(c.join(f)).unwrap() == std::fs::read(e.join(f)).unwrap(), "{f} differs");
    }
    std::fs::rename(root.join("states/moved.xyz"), root.join("states/end.xyz")).unwrap();
    // a frame with one grain too few, and one with two grains put on top of each other
    let lines: Vec<&str> = last.lines().collect();
    let short = format!("79\n{}\n", lines[1..lines.len() - 1].join("\n"));
    std::fs::write(root.join("states/end.xyz"), short).unwrap();
    let d = root.join("d");
    let e = run_scene(&s2, &opts(&d, false, None)).unwrap_err().to_string();
    assert!(e.starts_with("grains.from") && e.contains("holds 79 grains, the scene's grains.n is 80"), "{e}");
    let mut twice: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    twice[3] = twice[2].clone();
    std::fs::write(root.join("states/end.xyz"), twice.join("\n")).unwrap();
    let e = run_scene(&s2, &opts(&d, false, None)).unwrap_err().to_string();
    assert!(e.contains("line 4: grains 1 and 2 overlap"), "{e}");
    assert!(!d.join("timeseries.csv").exists());
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn killed_cli_run_resumes_to_the_same_files() {
    let exe = env!("CARGO_BIN_EXE_shallowbox");
    let root = tmp("cli_kill");
    let scene = root.join("scene.toml");
    let text = GOOD
        .replacen("periods = 12.0", "periods = 600.0", 1)
        .replacen("xyz_every = 8", "xyz_every = 200", 1)
        .replacen("checkpoint_every = 3", "checkpoint_every = 40", 1);
    std::fs::write(&scene, text).unwrap();
    let (a, b) = (root.join("a"), root.join("b"));
    let st = std::process::Command::new(exe)
        .args(["edmd", scene.to_str().unwrap(), "--quiet", "--out", a.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    let mut child = std::process::Command::new(exe)
        .args(["edmd", scene.to_str().unwrap(), "--quiet", "--out", b.to_str().unwrap()])
        .spawn()
        .unwrap();
    // kill it (SIGKILL) once a checkpoint exists
    let t0 = std::time::Instant::now();
    while !b.join("checkpoint.bin").exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    let st = std::process::Command::new(exe)
        .args(["edmd", scene.to_str().unwrap(), "--quiet", "--resume", "--out", b.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.len(), fb.len());
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(x.0, y.0);
        assert!(x.1 == y.1, "{} differs after kill + resume", x.0);
    }
    // the finished run extended through the command line: the same scene asking for more
    // periods continues it; asking for the same periods changes nothing
    let summary = std::fs::read(b.join("summary.json")).unwrap();
    let st = std::process::Command::new(exe)
        .args(["edmd", scene.to_str().unwrap(), "--quiet", "--resume", "--out", b.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(std::fs::read(b.join("summary.json")).unwrap(), summary, "a finished run was touched");
    let longer = std::fs::read_to_string(&scene).unwrap().replacen("periods = 600.0", "periods = 620.0", 1);
    std::fs::write(&scene, longer).unwrap();
    let st = std::process::Command::new(exe)
        .args(["edmd", scene.to_str().unwrap(), "--quiet", "--resume", "--out", b.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    let ts = std::fs::read_to_string(b.join("timeseries.csv")).unwrap();
    assert_eq!(ts.lines().count(), 1 + 2 * 620 + 1, "the extended time series ends at 620 T");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_corrupt_or_cut_checkpoint_is_refused_on_resume_and_the_intact_one_still_matches() {
    let root = tmp("corrupt");
    let scene = root.join("scene.toml");
    std::fs::write(&scene, GOOD).unwrap();
    let (a, b) = (root.join("a"), root.join("b"));
    let full = run_scene(&scene, &opts(&a, false, None)).unwrap();
    assert!(!run_scene(&scene, &opts(&b, false, Some(7))).unwrap().finished);
    let ck = b.join("checkpoint.bin");
    let good = std::fs::read(&ck).unwrap();
    let n = good.len();
    assert!(n > 1000, "checkpoint of {n} bytes");
    // magic, version digit, length field, scene text, grain state, caller's data, checksum
    let flips = [0, 7, 9, 40, n / 3, n / 2, n - 100, n - 9, n - 1];
    for &i in &flips {
        let mut bad = good.clone();
        bad[i] ^= 0x20;
        std::fs::write(&ck, &bad).unwrap();
        let t0 = std::time::Instant::now();
        let e = run_scene(&scene, &opts(&b, true, None)).unwrap_err().to_string();
        assert!(t0.elapsed().as_secs() < 10, "flip at {i}: took {:?}", t0.elapsed());
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains("checkpoint.bin"), "flip at {i}: {e}");
        let why = match i {
            0 => "not a shallowbox EDMD checkpoint",
            7 => "format version",
            _ => "corrupt",
        };
        assert!(e.contains(why), "flip at {i}: `{why}` not in {e}");
        if i > 16 && i < n - 8 {
            assert!(e.contains("checksum mismatch"), "flip at {i}: {e}");
        }
    }
    for cut in [0, 5, 12, 30, n / 2, n - 8, n - 1] {
        std::fs::write(&ck, &good[..cut]).unwrap();
        let e = run_scene(&scene, &opts(&b, true, None)).unwrap_err().to_string();
        assert!(e.contains("checkpoint.bin") && (e.contains("corrupt") || e.contains("not a")), "cut {cut}: {e}");
    }
    // a checkpoint of the previous format (magic SBXEDMD4) names both versions
    let mut old = b"SBXEDMD4".to_vec();
    old.extend_from_slice(&good[24..]);
    std::fs::write(&ck, &old).unwrap();
    let e = run_scene(&scene, &opts(&b, true, None)).unwrap_err().to_string();
    assert!(
        e.contains(&format!("format version 4, this build reads {}", shallowbox::edmd::checkpoint::VERSION)),
        "{e}"
    );
    // through the binary: exit 2, one line
    let mut bad = good.clone();
    bad[n / 2] ^= 0x01;
    std::fs::write(&ck, &bad).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_shallowbox"))
        .args(["edmd", scene.to_str().unwrap(), "--quiet", "--resume", "--out", b.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("checksum mismatch"), "{err}");
    // the intact checkpoint resumes to the unbroken run
    std::fs::write(&ck, &good).unwrap();
    let s = run_scene(&scene, &opts(&b, true, None)).unwrap();
    assert!(s.finished);
    assert_eq!(s.events, full.events);
    assert_eq!(s.mean_contrast.to_bits(), full.mean_contrast.to_bits());
    let _ = std::fs::remove_dir_all(&root);
}

/// A scene's `title` heads its figures and changes nothing else: the same run's data files are
/// byte-identical with and without it, its top views and animation differ; a title that is not
/// text is refused naming it, and a changed title is a changed scene on resume.
#[test]
fn a_title_heads_the_figures_only() {
    let root = tmp("title");
    let plain = GOOD.replacen("snapshot_every = 0", "snapshot_every = 6", 1);
    let titled = format!("title = \"Parabolic β = 0.25, Γ = 29\"\n{plain}");
    assert_eq!(Scene::from_toml(&titled, "t").unwrap().title.as_deref(), Some("Parabolic β = 0.25, Γ = 29"));
    assert_eq!(Scene::from_toml(&plain, "p").unwrap().title, None);
    let e = err_of(&format!("title = 3\n{plain}"));
    assert!(e.contains("title"), "{e}");
    let (sp, st) = (root.join("plain.toml"), root.join("titled.toml"));
    std::fs::write(&sp, &plain).unwrap();
    std::fs::write(&st, &titled).unwrap();
    let (a, b) = (root.join("a"), root.join("b"));
    run_scene(&sp, &opts(&a, false, None)).unwrap();
    run_scene(&st, &opts(&b, false, None)).unwrap();
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    for f in ["timeseries.csv", "profile.csv", "xyz/frame_000016.xyz"] {
        assert!(read(&a, f) == read(&b, f), "{f} differs with a title");
    }
    for f in ["top_000012.png", "contrast.png", "animation.png"] {
        assert!(read(&a, f) != read(&b, f), "{f} is the same with a title");
    }
    std::fs::write(&st, titled.replacen("0.25, Γ", "0.25 (renamed), Γ", 1)).unwrap();
    let e = run_scene(&st, &opts(&b, true, None)).unwrap_err().to_string();
    assert!(e.starts_with("title") && e.contains("scene changed"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}
