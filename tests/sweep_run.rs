//! Contrast sweeps (library level): shards + merge equal one run byte for byte, a killed sweep
//! resumes to the same CSV, a point's row depends neither on the thread count nor on which other
//! points ran. Tiny scenes (12σ × 4.65σ, ≤ 60 grains, 16 periods) keep this fast.
use shallowbox::edmd::batch::{self, BatchOpts};
use shallowbox::edmd::sweep::run::{merge, run_sweep, timing_path, Progress, SweepOpts};
use shallowbox::edmd::sweep::spec::{load, Resolved};
use shallowbox::edmd::sweep::table::row;
use std::path::{Path, PathBuf};

const SPEC: &str = r#"
title = "test"
out = "unused"
seed = 11
blocks = 4

[scene]
box = { lx = 12.0, ly = 4.65, height = 1.8 }
drive = { profile = "parabolic", beta = 0.5, omega = 3.0, amp = 0.29 }
grains = { n = 40 }
grain_grain = { rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }
grain_wall = { rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }
run = { periods = 16.0, warmup = 4.0, samples_per_period = 1, snapshot_every = 0, xyz_every = 0, checkpoint_every = 0, strip_width = 1.0, tc = 1e-5, chatter_window = 1e-9 }

[[axis]]
key = "drive.beta"
values = [0.22, 0.5, 0.78]

[[axis]]
key = "grains.n_over_monolayer"
min = 0.6
max = 1.0
n = 2
"#;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sb-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn resolved(d: &Path, text: &str) -> Resolved {
    let p = d.join("spec.toml");
    std::fs::write(&p, text).unwrap();
    load(&p).unwrap().resolve(false).unwrap()
}

fn none(_: Progress) {}

fn run(r: &Resolved, csv: &Path, threads: usize, shard: Option<(u64, u64)>, stop: Option<usize>) -> bool {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let o = SweepOpts { csv: csv.to_path_buf(), shard, fresh: false, stop_after: stop };
    pool.install(|| run_sweep(r, &o, &none)).unwrap().finished
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn shards_and_merge_equal_one_run_byte_for_byte() {
    let d = dir("shards");
    let r = resolved(&d, SPEC);
    let one = d.join("one.csv");
    assert!(run(&r, &one, 2, None, None));
    let mut parts = vec![];
    for k in 0..3 {
        let p = d.join(format!("s{k}.csv"));
        assert!(run(&r, &p, 1, Some((k, 3)), None));
        parts.push(p);
    }
    parts.reverse(); // input order does not matter
    let merged = d.join("merged.csv");
    let s = merge(&parts, &merged, Some(r.total())).unwrap();
    assert_eq!(s.rows, 6);
    assert_eq!(bytes(&one), bytes(&merged));
    // the timing sidecars are merged too: one row per point
    let t = String::from_utf8(bytes(&timing_path(&merged))).unwrap();
    assert_eq!(t.lines().count(), 7);
    // a missing shard is an error
    assert!(merge(&parts[..2], &d.join("bad.csv"), Some(r.total())).is_err());
}

#[test]
fn csv_does_not_depend_on_the_thread_count() {
    let d = dir("threads");
    let r = resolved(&d, SPEC);
    let (a, b) = (d.join("t1.csv"), d.join("t2.csv"));
    assert!(run(&r, &a, 1, None, None));
    assert!(run(&r, &b, 2, None, None));
    assert_eq!(bytes(&a), bytes(&b));
}

#[test]
fn a_point_does_not_depend_on_which_others_ran() {
    let d = dir("alone");
    let r = resolved(&d, SPEC);
    let all = d.join("all.csv");
    assert!(run(&r, &all, 2, None, None));
    let text = String::from_utf8(bytes(&all)).unwrap();
    // point 4 run alone, straight through the batch API
    let pt = r.point(4).unwrap();
    let b =
        batch::run(&pt.scene, &BatchOpts { blocks: r.blocks, random_samples: r.random_samples, ..Default::default() })
            .unwrap();
    let alone = row(&r, 4, &pt.values, &pt.scene, &b);
    assert_eq!(text.lines().nth(5).unwrap(), alone);
    // a smaller sweep holding points 0 and 1 at the same indices (the seed follows the index)
    let solo = SPEC.replace("values = [0.22, 0.5, 0.78]", "values = [0.22]");
    let r3 = resolved(&d, &solo);
    let s3 = d.join("solo.csv");
    assert!(run(&r3, &s3, 1, None, None));
    let t3 = String::from_utf8(bytes(&s3)).unwrap();
    assert_eq!(t3.lines().nth(1), text.lines().nth(1));
    assert_eq!(t3.lines().nth(2), text.lines().nth(2));
}

#[test]
fn killed_sweep_resumes_to_the_same_csv() {
    let d = dir("resume");
    let r = resolved(&d, SPEC);
    let fresh = d.join("fresh.csv");
    assert!(run(&r, &fresh, 2, None, None));
    let k = d.join("killed.csv");
    // stopped after 3 points have started: a partial file, no CSV
    assert!(!run(&r, &k, 2, None, Some(3)));
    assert!(!k.exists());
    let partial = PathBuf::from(format!("{}.partial", k.display()));
    let text = String::from_utf8(bytes(&partial)).unwrap();
    assert_eq!(text.lines().count(), 4, "{text}");
    // a torn last line, as a kill in mid-write leaves it
    std::fs::write(&partial, format!("{text}5,0.78,1,59,1.00")).unwrap();
    assert!(run(&r, &k, 1, None, None));
    assert_eq!(bytes(&fresh), bytes(&k));
    // resuming a complete sweep runs nothing and keeps the file
    assert!(run(&r, &k, 1, None, None));
    assert_eq!(bytes(&fresh), bytes(&k));
}

#[test]
fn a_partial_run_of_another_spec_is_not_mixed_in() {
    let d = dir("other");
    let r = resolved(&d, SPEC);
    let k = d.join("x.csv");
    assert!(!run(&r, &k, 1, None, Some(1)));
    let r2 = resolved(&d, &SPEC.replace("seed = 11", "seed = 12"));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let o = SweepOpts { csv: k.clone(), shard: None, fresh: false, stop_after: None };
    let e = pool.install(|| run_sweep(&r2, &o, &none)).unwrap_err().to_string();
    assert!(e.contains("another `seed`") && e.contains("--fresh"), "{e}");
    let r3 = resolved(&d, &SPEC.replace("periods = 16.0", "periods = 17.0"));
    let e = pool.install(|| run_sweep(&r3, &o, &none)).unwrap_err().to_string();
    assert!(e.contains("another `run.periods`"), "{e}");
    // how long points run on and how many placements give c_rand change rows too
    for (add, key) in [("max_periods = 64.0", "max_periods"), ("random_samples = 7", "random_samples")] {
        let rk = resolved(&d, &SPEC.replacen("seed = 11", &format!("seed = 11\n{add}"), 1));
        let e = pool.install(|| run_sweep(&rk, &o, &none)).unwrap_err().to_string();
        assert!(e.contains(&format!("another `{key}`")), "{e}");
    }
    // comments and whitespace are no change: it resumes to the unbroken CSV
    let commented = format!("# the same sweep\n{}", SPEC.replace("blocks = 4", "blocks   =   4   # s.e. blocks"));
    let r4 = resolved(&d, &commented);
    let s = pool.install(|| run_sweep(&r4, &o, &none)).unwrap();
    assert!(s.finished && s.resumed_from == 1, "resumed from {}", s.resumed_from);
    let fresh = d.join("fresh.csv");
    assert!(run(&r, &fresh, 1, None, None));
    assert_eq!(bytes(&fresh), bytes(&k));
}

#[test]
fn event_cap_stops_a_point_and_flags_it() {
    let d = dir("cap");
    let r = resolved(&d, &SPEC.replace("blocks = 4", "blocks = 4\nmax_events_per_point = 3000"));
    let a = d.join("cap.csv");
    assert!(run(&r, &a, 2, None, None));
    let text = String::from_utf8(bytes(&a)).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    for l in text.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        let t_end: f64 = c[col("t_end")].parse().unwrap();
        assert_eq!(c[col("truncated")], "1", "{l}");
        assert!(t_end < 16.0, "{l}");
        assert!(c[col("events")].parse::<u64>().unwrap() <= 3000);
        // stopped before the warm-up ended: the last half of the samples is averaged
        let samples: u64 = c[col("samples")].parse().unwrap();
        assert!(c[col("averaged")].parse::<u64>().unwrap() >= samples / 2);
    }
    // and still independent of the thread count
    let b = d.join("cap1.csv");
    assert!(run(&r, &b, 1, None, None));
    assert_eq!(bytes(&a), bytes(&b));
}

/// A point run on until its contrast converges is, sample for sample, the straight run of the
/// length it stopped at (with the warm-up grown in proportion); it stops at the first doubling
/// whose window halves agree, or at max_periods.
#[test]
fn a_point_run_to_convergence_is_the_straight_run_of_its_final_length() {
    let d = dir("converge");
    let r = resolved(&d, SPEC);
    let mut lengths = vec![];
    for p in 0..r.total() {
        let pt = r.point(p).unwrap();
        let opts = BatchOpts { blocks: 4, max_periods: Some(64.0), ..Default::default() };
        let b = batch::run(&pt.scene, &opts).unwrap();
        // run lengths 16, 32, 64: the end is one of them, below 64 only when converged
        let len = b.t_end;
        lengths.push((len, b.converged));
        assert!([16.0, 32.0, 64.0].contains(&len), "point {p}: t_end {len}");
        assert!(b.converged || len == 64.0, "point {p}");
        assert_eq!(b.t_avg_from, 4.0 * len / 16.0, "point {p}");
        // shorter lengths did not converge (or the run would have stopped there)
        let mut sc = pt.scene.clone();
        for short in [16.0, 32.0].into_iter().filter(|&l| l < len) {
            sc.run.periods = short;
            sc.run.warmup = 4.0 * short / 16.0;
            let s = batch::run(&sc, &BatchOpts { blocks: 4, ..Default::default() }).unwrap();
            assert!(!s.converged, "point {p}: converged at {short} but ran on to {len}");
        }
        sc.run.periods = len;
        sc.run.warmup = 4.0 * len / 16.0;
        let s = batch::run(&sc, &BatchOpts { blocks: 4, ..Default::default() }).unwrap();
        assert_eq!(s.converged, b.converged, "point {p}");
        assert_eq!((s.c.mean.to_bits(), s.c.se.to_bits()), (b.c.mean.to_bits(), b.c.se.to_bits()), "point {p}");
        assert_eq!(s.counts.events, b.counts.events, "point {p}");
        assert_eq!(s.a1.to_bits(), b.a1.to_bits());
    }
    // the spec's points exercise both: some converge at once, some run on
    assert!(lengths.iter().any(|l| l.0 == 16.0) && lengths.iter().any(|l| l.0 > 16.0), "{lengths:?}");
}

#[test]
fn a_partial_with_an_edited_or_repeated_row_is_refused_on_resume() {
    let d = dir("edited");
    let r = resolved(&d, SPEC);
    let k = d.join("e.csv");
    assert!(!run(&r, &k, 1, None, Some(2)));
    let partial = PathBuf::from(format!("{}.partial", k.display()));
    let text = String::from_utf8(bytes(&partial)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    let resume = || {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let o = SweepOpts { csv: k.clone(), shard: None, fresh: false, stop_after: None };
        pool.install(|| run_sweep(&r, &o, &none))
    };
    // a row whose point has another seed, another N, or another index than the spec gives
    let row1: Vec<&str> = lines[1].split(',').collect();
    let seed_col = 5; // index, beta, n_over (axis), n, n_over_monolayer, seed
    let edits = [
        {
            let mut c = row1.clone();
            let s = format!("{}1", c[seed_col]);
            c[seed_col] = &s;
            c.join(",")
        },
        {
            let mut c = row1.clone();
            c[3] = "7";
            c.join(",")
        },
        lines[1].replacen(row1[0], "3", 1),
    ];
    // as written, the rows are sealed: an edit the seal reaches is refused by its checksum
    let seal = PathBuf::from(format!("{}.seal", partial.display()));
    assert!(seal.exists());
    std::fs::write(&partial, format!("{}\n{}\n{}\n", lines[0], edits[0], lines[2])).unwrap();
    let err = resume().unwrap_err().to_string();
    assert!(err.contains("checksum mismatch") && err.contains("--fresh"), "{err}");
    // without the seal (a partial from before seals were kept), by the rows' own checks
    std::fs::remove_file(&seal).unwrap();
    for e in &edits {
        std::fs::write(&partial, format!("{}\n{e}\n{}\n", lines[0], lines[2])).unwrap();
        let err = resume().unwrap_err().to_string();
        assert!(err.contains("corrupt row") && err.contains("--fresh"), "{e}: {err}");
    }
    // the same point twice
    std::fs::write(&partial, format!("{}\n{}\n{}\n{}\n", lines[0], lines[1], lines[2], lines[1])).unwrap();
    let err = resume().unwrap_err().to_string();
    assert!(err.contains("corrupt row"), "{err}");
    // restored, it resumes to the unbroken CSV
    std::fs::write(&partial, &text).unwrap();
    assert!(resume().unwrap().finished);
    let fresh = d.join("fresh.csv");
    assert!(run(&r, &fresh, 2, None, None));
    assert_eq!(bytes(&fresh), bytes(&k));
}
