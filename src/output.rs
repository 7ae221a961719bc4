//! Output files of every command, written atomically: to `NAME.partial`, renamed to `NAME` when complete.
use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A buffered sink: stdout, or a file that appears under its name only once finished.
pub enum Sink {
    Stdout(BufWriter<std::io::Stdout>),
    File { w: BufWriter<File>, tmp: PathBuf, path: PathBuf },
}

impl Sink {
    pub fn open(path: Option<&Path>) -> Result<Sink> {
        match path {
            None => Ok(Sink::Stdout(BufWriter::with_capacity(1 << 16, std::io::stdout()))),
            Some(p) => {
                let tmp = partial_path(p);
                let f = File::create(&tmp).map_err(|e| Error::io(tmp.display(), e))?;
                Ok(Sink::File { w: BufWriter::with_capacity(1 << 16, f), tmp, path: p.to_path_buf() })
            }
        }
    }
    pub fn writer(&mut self) -> &mut dyn Write {
        match self {
            Sink::Stdout(w) => w,
            Sink::File { w, .. } => w,
        }
    }
    /// Flush and move the file into place.
    pub fn finish(self) -> Result<()> {
        match self {
            Sink::Stdout(mut w) => w.flush().map_err(|e| Error::io("stdout", e)),
            Sink::File { mut w, tmp, path } => {
                w.flush().map_err(|e| Error::io(tmp.display(), e))?;
                drop(w);
                std::fs::rename(&tmp, &path).map_err(|e| Error::io(path.display(), e))
            }
        }
    }
}

/// `dir/name` → `dir/name.partial`.
pub fn partial_path(p: &Path) -> PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// Write `bytes` to `path` atomically (write to a temporary, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = partial_path(path);
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(tmp.display(), e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path.display(), e))
}
