//! Helpers shared by the tests that run the real binary: a temporary directory removed on drop,
//! with a spec file in it.
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Run the binary in `dir` with a time bound: a run past it is killed and fails the test.
#[allow(dead_code)]
pub fn run_bounded(dir: &Path, args: &[&str], bound: Duration) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shallowbox"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run shallowbox");
    // drain the pipes while waiting, so a chatty run cannot block on a full pipe
    let mut out = c.stdout.take().unwrap();
    let mut err = c.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = std::io::Read::read_to_end(&mut out, &mut v);
        v
    });
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = std::io::Read::read_to_end(&mut err, &mut v);
        v
    });
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = c.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > bound {
            let _ = c.kill();
            let _ = c.wait();
            panic!("`shallowbox {}` ran past {bound:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Output { status, stdout: t_out.join().unwrap(), stderr: t_err.join().unwrap() }
}

/// A fresh directory under the system temp dir, named after the test crate, process and `name`.
pub struct Tmp(pub PathBuf);

impl Tmp {
    pub fn new(name: &str) -> Self {
        let p =
            std::env::temp_dir().join(format!("shallowbox-{}-{}-{name}", env!("CARGO_CRATE_NAME"), std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Tmp(p)
    }
    /// Write `text` as `spec.toml` in the directory.
    #[allow(dead_code)]
    pub fn spec(&self, text: &str) -> PathBuf {
        let p = self.0.join("spec.toml");
        std::fs::write(&p, text).unwrap();
        p
    }
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
