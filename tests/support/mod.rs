//! Helpers shared by the tests that run the real binary: a temporary directory removed on drop,
//! with a spec file in it.
use std::path::PathBuf;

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
