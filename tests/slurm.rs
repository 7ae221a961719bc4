//! scripts/slurm_sweep.sh on a real SLURM cluster (scripts/slurm_cluster.sh brings up one node):
//! a sweep submitted as a job array merges to the CSV of an unsharded run byte for byte; a
//! cancelled task resubmitted alone (`--tasks K`) still writes shard K of N and the merge still
//! matches; a task resubmitted with plain `sbatch --array=K` finds its shard complete and the
//! merge done; a bad spec is refused before anything is submitted. Without `sbatch` on PATH the test
//! is skipped, unless CI is set: then SLURM must be there and work.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");
const SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/slurm_sweep.sh");

// 8 points of 6 periods, 30–50 grains: about a CPU-second each. The `out` line has single quotes
// and a trailing comment, which a line-based parser of the spec gets wrong.
const SPEC: &str = r#"
title = "slurm test"
out = 'out/t' # prefix of the shards and the merged CSV
seed = 3
blocks = 4

[scene]
box = { lx = 12.0, ly = 4.65, height = 1.8 }
drive = { profile = "parabolic", beta = 0.5, omega = 3.0, amp = 0.29 }
grains = { n = 40 }
grain_grain = { rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }
grain_wall = { rn = 0.91, rt = 0.91, mu_s = 0.17, mu_d = 0.10 }
run = { periods = 6.0, warmup = 2.0, samples_per_period = 1, snapshot_every = 0, xyz_every = 0, checkpoint_every = 0, strip_width = 1.0, tc = 1e-5, chatter_window = 1e-9 }

[[axis]]
key = "drive.beta"
values = [0.2, 0.4, 0.6, 0.8]
[[axis]]
key = "grains.n"
values = [30, 50]

[full]
set = { "run.periods" = 4000.0 }

[[figure]]
kind = "heatmap"
file = "out/map.png"
x = "drive.beta"
y = "grains.n"
"#;

fn slurm_available() -> bool {
    let ci = std::env::var_os("CI").is_some();
    let have = Command::new("sbatch").arg("--version").output().is_ok_and(|o| o.status.success());
    if !have {
        assert!(!ci, "CI is set but sbatch is not on PATH: run scripts/slurm_cluster.sh first");
        eprintln!("skipped: sbatch not on PATH (set CI to require SLURM)");
        return false;
    }
    let up = Command::new("sinfo").args(["-h", "-o", "%T"]).output();
    let up = up.is_ok_and(|o| o.status.success() && !String::from_utf8_lossy(&o.stdout).trim().is_empty());
    if !up {
        assert!(!ci, "CI is set but sinfo shows no node: run scripts/slurm_cluster.sh first");
        eprintln!("skipped: no SLURM node answers (scripts/slurm_cluster.sh starts one)");
        return false;
    }
    true
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("sb-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The SLURM job logs of the test directory, for failure messages.
fn logs(d: &Path) -> String {
    let mut s = String::new();
    let mut names: Vec<PathBuf> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    for p in names.iter().filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("slurm-")) {
        s += &format!("--- {}\n{}", p.display(), std::fs::read_to_string(p).unwrap_or_default());
    }
    s
}

fn submit(d: &Path, args: &[&str]) -> String {
    let o = Command::new(SCRIPT).current_dir(d).env("SHALLOWBOX", BIN).args(args).output().unwrap();
    assert!(o.status.success(), "submit {args:?}: {}", text(&o));
    let job = String::from_utf8_lossy(&o.stdout).trim().to_string();
    assert!(!job.is_empty() && job.chars().all(|c| c.is_ascii_digit()), "no job id from submit: {}", text(&o));
    job
}

/// Wait until no task of `job` is pending or running.
fn wait(d: &Path, job: &str, limit: Duration) {
    let t0 = Instant::now();
    loop {
        let o = Command::new("squeue").args(["-h", "-j", job, "-o", "%i %T"]).output().unwrap();
        let q = String::from_utf8_lossy(&o.stdout).to_string();
        if q.trim().is_empty() {
            return;
        }
        if t0.elapsed() > limit {
            let _ = Command::new("scancel").arg(job).status();
            panic!("job {job} not done after {limit:?}:\n{q}\n{}", logs(d));
        }
        std::thread::sleep(Duration::from_millis(300));
    }
}

/// State of one array task (`JOB_K`) in squeue, empty once it left the queue.
fn task_state(job: &str, k: u64) -> String {
    let o = Command::new("squeue").args(["-h", "-j", &format!("{job}_{k}"), "-o", "%T"]).output().unwrap();
    String::from_utf8_lossy(&o.stdout).trim().to_string()
}

fn unsharded(d: &Path, extra: &[&str], out: &str) -> Vec<u8> {
    let o = Command::new(BIN).current_dir(d).args(["sweep", "spec.toml", "--quiet", "--out", out]).args(extra).output();
    let o = o.unwrap();
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read(d.join(out)).unwrap()
}

#[test]
fn job_array_merges_to_the_unsharded_csv_also_after_a_cancelled_task_is_resubmitted() {
    if !slurm_available() {
        return;
    }
    let d = dir();
    std::fs::write(d.join("spec.toml"), SPEC).unwrap();

    // a bad spec is refused at submit time, naming the key, and nothing is submitted
    std::fs::write(d.join("bad.toml"), SPEC.replace("values = [30, 50]", "values = [30, 30]")).unwrap();
    let o = Command::new(SCRIPT).current_dir(&d).env("SHALLOWBOX", BIN).args(["--shards", "2", "bad.toml"]).output();
    let o = o.unwrap();
    assert!(!o.status.success() && o.stdout.is_empty(), "bad spec submitted: {}", text(&o));
    assert!(text(&o).contains("grains.n") && text(&o).contains("twice"), "{}", text(&o));
    // a task outside the shards is refused too
    let o = Command::new(SCRIPT).current_dir(&d).args(["--shards", "3", "--tasks", "3", "spec.toml"]).output();
    assert!(!o.unwrap().status.success());

    // 1. the whole array, one CPU per task
    let one = unsharded(&d, &[], "one.csv");
    let job = submit(&d, &["--shards", "3", "--cpus", "1", "spec.toml"]);
    wait(&d, &job, Duration::from_secs(60));
    let merged = std::fs::read(d.join("out/t.csv")).unwrap_or_else(|_| panic!("no merged CSV:\n{}", logs(&d)));
    assert_eq!(merged, one, "merged CSV differs from the unsharded run\n{}", logs(&d));
    assert!(d.join("out/map.png").exists(), "figure not drawn\n{}", logs(&d));
    assert!(!d.join("out/t.merge.lock").exists());

    // 2. the [full] variant, task 1 cancelled, then resubmitted alone
    let one_full = unsharded(&d, &["--full"], "one_full.csv");
    assert_ne!(one_full, one);
    let job = submit(&d, &["--shards", "3", "--cpus", "1", "spec.toml", "--full"]);
    // cancelled once its points run (its shard takes about 3 CPU-s): it leaves a .partial
    let partial = d.join("out/t_full.shard-1-of-3.csv.partial");
    let t0 = Instant::now();
    while !partial.exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(task_state(&job, 1) == "RUNNING", "task 1 not running: `{}`\n{}", task_state(&job, 1), logs(&d));
    let st = Command::new("scancel").arg(format!("{job}_1")).status().unwrap();
    assert!(st.success());
    wait(&d, &job, Duration::from_secs(60));
    assert!(partial.exists(), "task 1 left no partial file\n{}", logs(&d));
    assert!(d.join("out/t_full.shard-0-of-3.csv").exists(), "{}", logs(&d));
    assert!(d.join("out/t_full.shard-2-of-3.csv").exists(), "{}", logs(&d));
    assert!(!d.join("out/t_full.shard-1-of-3.csv").exists(), "task 1 was not cancelled in time\n{}", logs(&d));
    assert!(!d.join("out/t_full.csv").exists(), "merged with a shard missing\n{}", logs(&d));
    let job = submit(&d, &["--shards", "3", "--cpus", "1", "--tasks", "1", "spec.toml", "--full"]);
    wait(&d, &job, Duration::from_secs(60));
    assert!(!d.join("out/t_full.shard-0-of-1.csv").exists());
    let merged = std::fs::read(d.join("out/t_full.csv")).unwrap_or_else(|_| panic!("no merged CSV:\n{}", logs(&d)));
    assert_eq!(merged, one_full, "merged CSV after the resubmitted task differs\n{}", logs(&d));
    // the full variant drew its own figure, the default one is untouched
    assert!(d.join("out/map_full.png").exists());

    // 3. plain `sbatch --array=0` with the shard count exported: shard 0 is complete, so nothing
    //    runs and the merged CSV is not rewritten
    let o = Command::new("sbatch")
        .current_dir(&d)
        .args(["--parsable", "--array=0", "--cpus-per-task=1", "--output=slurm-%A_%a.out"])
        .arg(format!("--export=ALL,SHALLOWBOX_SHARDS=3,SHALLOWBOX={BIN}"))
        .args([SCRIPT, "spec.toml", "--full"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let job = String::from_utf8_lossy(&o.stdout).trim().to_string();
    wait(&d, &job, Duration::from_secs(60));
    let log = std::fs::read_to_string(d.join(format!("slurm-{job}_0.out"))).unwrap_or_default();
    assert!(log.contains("is complete") && log.contains("already merged"), "{log}");
    assert_eq!(std::fs::read(d.join("out/t_full.csv")).unwrap(), one_full);
    assert!(!d.join("out/t_full.shard-0-of-1.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}
