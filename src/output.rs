//! Output files of every command. A regular file (or a new one) is written to `NAME.partial` and
//! renamed to `NAME` when complete; a character device, FIFO or socket is written as a stream
//! (never replaced); a directory is refused before any work.
use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// What an output path names. Streams are opened for appending, so `--out /dev/stdout` after a
/// shell's `>>` adds to the file instead of overwriting its start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A regular file, or nothing yet: written atomically through `NAME.partial`.
    File,
    /// A device, FIFO or socket: opened and written in place.
    Stream,
}

/// Classify an output path before any work (`field` names the flag or key in errors). Refuses
/// an empty path, a directory, and a path under something that is not a directory.
pub fn check_target(field: &str, path: &Path) -> Result<Target> {
    if path.as_os_str().is_empty() {
        return Err(Error::invalid(field, "empty path: give a file name"));
    }
    // a link to `/dev/stdout` or `/proc/self/fd/1` names an open file as much as the path itself
    let target = final_path(path);
    let special = is_special(path) || is_special(&target);
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => {
            Err(Error::invalid(field, format!("{} is a directory; give a file name", path.display())))
        }
        // /dev/stdout and /proc/self/fd/N name an open file: write into it, never rename over it
        Ok(m) if m.is_file() && !special => Ok(Target::File),
        Ok(_) => Ok(Target::Stream),
        Err(_) if special => Err(Error::invalid(field, format!("{} does not exist", target.display()))),
        Err(_) => {
            // a dangling link: its target is created, in the target's directory
            if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
                if let Ok(m) = std::fs::metadata(dir) {
                    if !m.is_dir() {
                        return Err(Error::invalid(field, format!("{} is not a directory", dir.display())));
                    }
                }
            }
            Ok(Target::File)
        }
    }
}

/// Refuse an input that must be a regular file where a directory, device or FIFO stands in its
/// place, before it is opened: `/dev/zero` would never end, and opening a FIFO waits for a
/// writer.
pub fn refuse_irregular(path: &Path) -> Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => {
            Err(Error::invalid(&path.display().to_string(), "not a regular file (a directory, device or FIFO)"))
        }
        _ => Ok(()),
    }
}

/// An input file that must be a regular file, opened for reading ([`refuse_irregular`]).
pub fn open_regular(path: &Path) -> Result<File> {
    refuse_irregular(path)?;
    File::open(path).map_err(|e| Error::io(path.display(), e))
}

/// The bytes of an input file that must be a regular file ([`refuse_irregular`]).
pub fn read_regular_bytes(path: &Path) -> Result<Vec<u8>> {
    refuse_irregular(path)?;
    std::fs::read(path).map_err(|e| Error::io(path.display(), e))
}

/// The text of a file that an output keeps beside it (a seal, a spec record or marker, a trace
/// read back for its figure): `None` where there is none; anything but a regular file of UTF-8
/// text in its place, or a file that cannot be read, is an error that names it (never taken for
/// a missing file).
pub fn read_side(path: &Path) -> Result<Option<String>> {
    // (a dangling link is no file either)
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        _ => read_regular(path).map(Some),
    }
}

/// [`read_regular_bytes`] as UTF-8 text.
pub fn read_regular(path: &Path) -> Result<String> {
    let bytes = read_regular_bytes(path)?;
    String::from_utf8(bytes).map_err(|_| Error::invalid(&path.display().to_string(), "not UTF-8 text"))
}

/// Largest spec file read (a scene with an inline frame of 10⁵ grains is a few MB).
pub const MAX_SPEC_BYTES: u64 = 64 << 20;

/// The text of a spec file, which may also be a pipe (`/dev/stdin`): at most
/// [`MAX_SPEC_BYTES`], so that a device such as `/dev/zero` is refused instead of read for ever.
pub fn read_spec_text(path: &Path) -> Result<String> {
    use std::io::Read;
    let name = path.display().to_string();
    if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
        return Err(Error::invalid(&name, "is a directory, not a spec file"));
    }
    let f = File::open(path).map_err(|e| Error::io(&name, e))?;
    let mut bytes = Vec::new();
    f.take(MAX_SPEC_BYTES + 1).read_to_end(&mut bytes).map_err(|e| Error::io(&name, e))?;
    if bytes.len() as u64 > MAX_SPEC_BYTES {
        return Err(Error::invalid(&name, "larger than 64 MB: not a spec file"));
    }
    String::from_utf8(bytes).map_err(|_| Error::invalid(&name, "not UTF-8 text"))
}

/// A path under `/dev` or `/proc`: an open file or a device, never replaced.
fn is_special(path: &Path) -> bool {
    path.starts_with("/dev") || path.starts_with("/proc")
}

/// The file a rename must replace: `path` itself, or the file a symbolic link at `path` points
/// to (so that the link stays a link), followed link by link (a relative target read from the
/// link's directory) also where the last one does not exist yet: a dangling link gets its target
/// created. A link is not followed into `/dev` or `/proc` (`/dev/stdout` and `/proc/self/fd/1`
/// name the open file, not the path they point to).
pub fn final_path(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    // as the system does, give up on a chain of more than 40 links (a loop)
    for _ in 0..40 {
        if is_special(&p) {
            break;
        }
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let Ok(t) = std::fs::read_link(&p) else { break };
                p = match p.parent() {
                    Some(d) if t.is_relative() => d.join(t),
                    _ => t,
                };
            }
            _ => break,
        }
    }
    p
}

/// [`final_path`] of an output about to be written: where it is a link (dangling, perhaps into
/// a directory not made yet), the target's directory is made, as a command makes the directory
/// of a plain output path.
pub fn final_file(path: &Path) -> Result<PathBuf> {
    let p = final_path(path);
    if p != path {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            make_dir(dir)?;
        }
    }
    Ok(p)
}

/// Check an output prefix and the files named after it (`files`), before any work.
pub fn check_prefix(field: &str, prefix: &Path, files: &[PathBuf]) -> Result<()> {
    if prefix.as_os_str().is_empty() {
        return Err(Error::invalid(field, "empty path: give a file name prefix"));
    }
    // `dir/`, `dir/.` or an existing directory: the files would land beside it or hidden in it
    let text = prefix.as_os_str().to_string_lossy();
    let stem_less = text.ends_with('/') || !matches!(prefix.file_name(), Some(n) if n != "." && n != "..");
    if stem_less || prefix.is_dir() {
        return Err(Error::invalid(
            field,
            format!("{} names a directory; give a file name prefix (as in DIR/name)", prefix.display()),
        ));
    }
    for f in files {
        check_target(field, f)?;
    }
    Ok(())
}

/// A path as the file it names, for comparing two outputs: absolute, `.` and `..` taken out,
/// a link at it followed to its target (existing or not), and its directory (and the file
/// itself, when it exists) with links resolved.
pub fn file_key(p: &Path) -> PathBuf {
    let clean = absolute_clean(p);
    // a link names the file it points to, also before that file exists
    let target = final_path(&clean);
    let clean = if target != clean { absolute_clean(&target) } else { clean };
    if let Ok(c) = std::fs::canonicalize(&clean) {
        return c;
    }
    match (clean.parent().map(std::fs::canonicalize), clean.file_name()) {
        (Some(Ok(dir)), Some(name)) => dir.join(name),
        _ => clean,
    }
}

/// `p` made absolute, with `.` and `..` taken out.
fn absolute_clean(p: &Path) -> PathBuf {
    use std::path::Component;
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
    };
    let mut clean = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                clean.pop();
            }
            c => clean.push(c),
        }
    }
    clean
}

/// Refuse (naming `field`) an output that is one of the `inputs` (what each is, and its path):
/// writing it would destroy the input, and so would its temporary (`.partial`, created empty)
/// or its lock (removed at the end). Compared as the files the paths name (`file_key`).
pub fn check_apart(field: &str, outputs: &[PathBuf], inputs: &[(&str, &Path)]) -> Result<()> {
    let ins: Vec<(PathBuf, &str, &Path)> = inputs.iter().map(|(w, p)| (file_key(p), *w, *p)).collect();
    for o in outputs {
        for f in [o.clone(), partial_path(o), lock_path(o)] {
            let k = file_key(&f);
            if let Some((_, what, p)) = ins.iter().find(|(q, ..)| *q == k) {
                let via = if f == *o { String::new() } else { format!(" (through {})", f.display()) };
                return Err(Error::invalid(
                    field,
                    format!("`{}`{via} is {what} ({}): it would be overwritten", o.display(), p.display()),
                ));
            }
        }
    }
    Ok(())
}

/// An error of writing `path`; a reader that closed the pipe is `Error::Closed`, not a failure.
pub fn write_error(path: impl std::fmt::Display, e: std::io::Error) -> Error {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Error::Closed
    } else {
        Error::io(path, e)
    }
}

/// A buffered sink: stdout, a stream opened in place, or a file that appears under its name only
/// once finished (dropped unfinished, it removes its `.partial`).
pub enum Sink {
    Stdout(BufWriter<std::io::Stdout>),
    Stream { w: BufWriter<File>, path: PathBuf },
    File { w: Option<BufWriter<File>>, tmp: PathBuf, path: PathBuf },
}

impl Sink {
    pub fn open(path: Option<&Path>) -> Result<Sink> {
        let Some(p) = path else {
            return Ok(Sink::Stdout(BufWriter::with_capacity(1 << 16, std::io::stdout())));
        };
        match check_target("--out", p)? {
            Target::Stream => {
                let f = std::fs::OpenOptions::new().append(true).open(p).map_err(|e| Error::io(p.display(), e))?;
                Ok(Sink::Stream { w: BufWriter::with_capacity(1 << 16, f), path: p.to_path_buf() })
            }
            Target::File => {
                let p = final_file(p)?;
                let tmp = partial_path(&p);
                let f = File::create(&tmp).map_err(|e| Error::io(tmp.display(), e))?;
                Ok(Sink::File { w: Some(BufWriter::with_capacity(1 << 16, f)), tmp, path: p })
            }
        }
    }
    pub fn writer(&mut self) -> &mut dyn Write {
        match self {
            Sink::Stdout(w) => w,
            Sink::Stream { w, .. } => w,
            Sink::File { w, .. } => w.as_mut().expect("a sink is written only before finish"),
        }
    }
    /// Flush and move the file into place.
    pub fn finish(mut self) -> Result<()> {
        match &mut self {
            Sink::Stdout(w) => w.flush().map_err(|e| write_error("stdout", e)),
            Sink::Stream { w, path } => w.flush().map_err(|e| write_error(path.display(), e)),
            Sink::File { w, tmp, path } => {
                let mut f = w.take().expect("finish runs once");
                f.flush().map_err(|e| Error::io(tmp.display(), e))?;
                drop(f);
                std::fs::rename(&*tmp, &*path).map_err(|e| Error::io(path.display(), e))
            }
        }
    }
}

impl Drop for Sink {
    fn drop(&mut self) {
        if let Sink::File { w, tmp, .. } = self {
            if w.take().is_some() {
                let _ = std::fs::remove_file(&*tmp);
            }
        }
    }
}

/// `,x`, or `,` alone where `x` is not finite: in a CSV row an undefined value is an empty
/// field, never NaN or inf.
pub fn push_num(s: &mut String, x: f64) {
    if x.is_finite() {
        use std::fmt::Write as _;
        let _ = write!(s, ",{x}");
    } else {
        s.push(',');
    }
}

/// Write `text` to stdout; a closed pipe is `Error::Closed`, a full disk an error, never a panic.
pub fn print(text: &str) -> Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_all(text.as_bytes()).and_then(|_| o.flush()).map_err(|e| write_error("stdout", e))
}

/// Remove an output already written by a command that then failed (a regular file only; a
/// stream's bytes are gone anyway).
pub fn discard(path: &Path) {
    if let Ok(Target::File) = check_target("output", path) {
        let _ = std::fs::remove_file(final_path(path));
    }
}

/// One writer per output: an exclusive lock on `NAME.lock`, removed when dropped.
#[derive(Debug)]
pub struct Lock {
    file: Option<File>,
    path: PathBuf,
}

/// Create directory `path` and its parents; where something in the way is not a directory, the
/// error names it (instead of the system's "File exists").
pub fn make_dir(path: &Path) -> Result<()> {
    check_dir(&path.display().to_string(), path)?;
    std::fs::create_dir_all(path).map_err(|e| Error::io(path.display(), e))
}

/// Longest file name a directory entry may have (bytes; Linux's NAME_MAX).
const NAME_MAX: usize = 255;

/// Refuse (naming `field`) outputs whose files cannot be made: one of `files` (every name the
/// output's run creates, temporaries included) with a longer name than a file may have, or a
/// directory for them (the nearest one that exists of `dir`'s ancestors) in which no file can
/// be created, as found by creating and removing one there. Run before any work, so that a run
/// does not fail at its first output, or `--check` pass for a job that cannot write.
pub fn check_writable(field: &str, dir: &Path, files: &[PathBuf]) -> Result<()> {
    for f in files {
        let n = f.file_name().map_or(0, |n| n.len());
        if n > NAME_MAX {
            return Err(Error::invalid(
                field,
                format!(
                    "the run would write {}, a file name {n} bytes long, over the {NAME_MAX} a file name may have; \
                     give a shorter name",
                    f.display()
                ),
            ));
        }
    }
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let there = dir.ancestors().find(|a| !a.as_os_str().is_empty() && a.is_dir()).unwrap_or(Path::new("."));
    let probe = there.join(format!(".shallowbox-write-check-{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        // one left by a killed process of the same id: the directory is writable
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => Err(Error::invalid(field, format!("cannot create files in {}: {e}", there.display()))),
    }
}

/// Whether directory `path` is there or can be made, without making it: refused (naming `field`)
/// where something in the way is not a directory.
pub fn check_dir(field: &str, path: &Path) -> Result<()> {
    for a in path.ancestors().filter(|a| !a.as_os_str().is_empty()) {
        if let Ok(m) = std::fs::metadata(a) {
            if !m.is_dir() {
                return Err(Error::invalid(
                    field,
                    format!("cannot make directory {}: {} exists and is not a directory", path.display(), a.display()),
                ));
            }
            break;
        }
    }
    Ok(())
}

/// The lock file of output `path`: `path.lock`, with `path` in its canonical spelling (absolute,
/// links resolved, a trailing `/` or `/.` dropped), so that every spelling of one output takes
/// one lock. Where neither `path` nor its directory exists yet, `path` as given.
pub fn lock_path(path: &Path) -> PathBuf {
    let canonical = std::fs::canonicalize(path).ok().or_else(|| {
        let name = path.file_name()?;
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::canonicalize(dir).ok().map(|d| d.join(name))
    });
    suffixed(&canonical.unwrap_or_else(|| path.to_path_buf()), ".lock")
}

/// Take the lock of output `path`, or refuse at once when another run holds it (under any
/// spelling of the path).
pub fn lock(path: &Path) -> Result<Lock> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        make_dir(dir)?;
    }
    let lp = lock_path(path);
    loop {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lp)
            .map_err(|e| Error::io(lp.display(), e))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(Error::invalid(
                    &path.display().to_string(),
                    format!(
                        "another run is writing this output (it holds {}); wait for it or choose another output",
                        lp.display()
                    ),
                ))
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(lp.display(), e)),
        }
        // the holder before us may have removed the file after we opened it: lock the file
        // that is there now
        use std::os::unix::fs::MetadataExt;
        let same = match (f.metadata(), std::fs::metadata(&lp)) {
            (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
            _ => false,
        };
        if same {
            return Ok(Lock { file: Some(f), path: lp });
        }
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        // remove while still holding the lock, then release it
        let _ = std::fs::remove_file(&self.path);
        drop(self.file.take());
    }
}

/// `prefix.ext`: the extension appended to the whole prefix (`beta0.5` → `beta0.5.csv`, where
/// `Path::with_extension` would take `.5` for an extension and replace it).
pub fn with_ext(prefix: &Path, ext: &str) -> PathBuf {
    suffixed(prefix, &format!(".{ext}"))
}

/// `dir/name` → `dir/name.partial`.
pub fn partial_path(p: &Path) -> PathBuf {
    suffixed(p, ".partial")
}

/// `p` with `tail` appended to its last component.
fn suffixed(p: &Path, tail: &str) -> PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push(tail);
    PathBuf::from(s)
}

/// Write `bytes` to `path` atomically (write to a temporary, then rename), or in place if `path`
/// is a stream. A failed write leaves no temporary behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] of what `write` puts into a buffered writer, for outputs too large to hold
/// in memory twice (checkpoints, XYZ frames of 10⁵ grains).
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    write_atomic_staged(path, partial_path, write)
}

/// `dir/name` → `dir/name.final.tmp`: the temporary of an output whose `.partial` name holds
/// something else (a sweep's resumable rows, its spec marker).
pub fn final_tmp_path(p: &Path) -> PathBuf {
    suffixed(p, ".final.tmp")
}

/// [`write_atomic_with`] through the temporary `stage(file)` instead of `file.partial` (`file`
/// the regular file written: `path`, or where the link at `path` points).
pub fn write_atomic_staged(
    path: &Path,
    stage: impl Fn(&Path) -> PathBuf,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    if check_target("output", path)? == Target::Stream {
        let f = std::fs::OpenOptions::new().append(true).open(path).map_err(|e| Error::io(path.display(), e))?;
        let mut w = BufWriter::with_capacity(1 << 16, f);
        return write(&mut w).and_then(|_| w.flush()).map_err(|e| write_error(path.display(), e));
    }
    let path = final_file(path)?;
    let tmp = stage(&path);
    let written = File::create(&tmp).and_then(|f| {
        let mut w = BufWriter::with_capacity(1 << 16, f);
        write(&mut w)?;
        w.flush()
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(tmp.display(), e));
    }
    commit(&tmp, &path)
}

/// Move a finished temporary `tmp` to `path`: a rename, or for a stream target a copy of its
/// bytes into the stream; `tmp` is gone afterwards either way.
pub fn commit(tmp: &Path, path: &Path) -> Result<()> {
    let r = match check_target("output", path) {
        Ok(Target::File) => {
            final_file(path).and_then(|p| std::fs::rename(tmp, p).map_err(|e| Error::io(path.display(), e)))
        }
        Ok(Target::Stream) => (|| {
            let mut src = File::open(tmp).map_err(|e| Error::io(tmp.display(), e))?;
            let mut dst =
                std::fs::OpenOptions::new().append(true).open(path).map_err(|e| Error::io(path.display(), e))?;
            std::io::copy(&mut src, &mut dst).map(|_| ()).map_err(|e| write_error(path.display(), e))
        })(),
        Err(e) => Err(e),
    };
    if r.is_err() || tmp.exists() {
        let _ = std::fs::remove_file(tmp);
    }
    r
}

/// `NAME` → `NAME.seal`: the running checksums of an append-only partial file.
pub fn seal_path(p: &Path) -> PathBuf {
    suffixed(p, ".seal")
}

/// An append-only file of rows (the resumable `.partial` rows of `map` and `sweep`) sealed
/// append by append: after each append's bytes are flushed, a line "LENGTH CHECKSUM" (the
/// file's length and the 64-bit FNV-1a checksum of its bytes up to there) is appended to
/// `NAME.seal`. On resume ([`check_seal`]) every recorded length the file reaches must give its
/// checksum, so a changed byte is refused, and the file is cut back to the last length it
/// reaches: rows written after the last seal line (a kill in between), or a cut file, lose only
/// what follows that length, which is run again.
pub struct SealedRows {
    file: File,
    seal: File,
    path: PathBuf,
    len: u64,
    hash: u64,
}

impl SealedRows {
    /// A new file holding `head` (any old one and its seal replaced).
    pub fn create(path: &Path, head: &[u8]) -> Result<SealedRows> {
        let sp = seal_path(path);
        let _ = std::fs::remove_file(&sp);
        // rows go into a regular file only (a FIFO would wait for a reader)
        refuse_irregular(path)?;
        let file = File::create(path).map_err(|e| Error::io(path.display(), e))?;
        let seal = File::create(&sp).map_err(|e| Error::io(sp.display(), e))?;
        let mut s = SealedRows { file, seal, path: path.to_path_buf(), len: 0, hash: fnv_start() };
        s.append(head)?;
        Ok(s)
    }

    /// The file as it is after [`check_seal`] and the rows' own reading, to be appended to: its
    /// seal rewritten for its present length.
    pub fn reopen(path: &Path) -> Result<SealedRows> {
        let sp = seal_path(path);
        let marks = match read_side(&sp)? {
            Some(old) => seal_marks(&old, &sp, path)?,
            None => Vec::new(),
        };
        let size = std::fs::metadata(path).map_err(|e| Error::io(path.display(), e))?.len();
        // `check_seal` has just verified the file up to its last sealed length, where it now
        // ends; a file without a seal is hashed here
        let (len, hash) = match marks.iter().rev().find(|m| m.0 == size) {
            Some(&m) => m,
            None => hash_prefix(path, u64::MAX, &[])?.0,
        };
        // the earlier lengths the file still holds, then its own
        let mut text = String::new();
        for (n, h) in marks.into_iter().filter(|m| m.0 < len) {
            text.push_str(&format!("{n} {h:016x}\n"));
        }
        text.push_str(&format!("{len} {hash:016x}\n"));
        write_atomic(&sp, text.as_bytes())?;
        let seal = std::fs::OpenOptions::new().append(true).open(&sp).map_err(|e| Error::io(sp.display(), e))?;
        let file = std::fs::OpenOptions::new().append(true).open(path).map_err(|e| Error::io(path.display(), e))?;
        Ok(SealedRows { file, seal, path: path.to_path_buf(), len, hash })
    }

    /// Append `bytes`, flush them, then seal them.
    pub fn append(&mut self, bytes: &[u8]) -> Result<()> {
        self.file.write_all(bytes).and_then(|_| self.file.flush()).map_err(|e| write_error(self.path.display(), e))?;
        self.len += bytes.len() as u64;
        self.hash = crate::edmd::checkpoint::fnv1a64_on(self.hash, bytes);
        let line = format!("{} {:016x}\n", self.len, self.hash);
        self.seal.write_all(line.as_bytes()).and_then(|_| self.seal.flush()).map_err(|e| write_error("seal", e))
    }
}

fn fnv_start() -> u64 {
    crate::edmd::checkpoint::fnv1a64(&[])
}

/// Keep only the sealed part of the partial rows in `path` ([`SealedRows`]): every length in
/// its seal that the file reaches must give the recorded checksum (else one error line, "rerun
/// with --fresh"), and the file is cut back to the last of them. A file without a seal (from
/// before seals were kept) is left to the rows' own checks.
pub fn check_seal(path: &Path) -> Result<()> {
    refuse_irregular(path)?;
    let sp = seal_path(path);
    let Some(seal) = read_side(&sp)? else { return Ok(()) };
    let name = path.display().to_string();
    let bad = |what: String| Error::invalid(&name, format!("{what}; rerun with --fresh"));
    let marks = seal_marks(&seal, &sp, path)?;
    let size = std::fs::metadata(path).map_err(|e| Error::io(path.display(), e))?.len();
    // the first seal line follows the first append (the header): an empty seal leaves that
    // line unsealed (a kill in between), never a row
    if marks.is_empty() && size > 0 && holds_a_row(path)? {
        return Err(bad(format!("its seal {} is empty but the file holds rows", sp.display())));
    }
    let reached: Vec<u64> = marks.iter().map(|m| m.0).filter(|&n| n <= size).collect();
    let ((_, _), got) = hash_prefix(path, reached.last().copied().unwrap_or(0), &reached)?;
    for (&(n, h), &g) in marks.iter().zip(&got) {
        if g != h {
            return Err(bad(format!(
                "its rows were changed since they were written (checksum mismatch in its first {n} bytes)"
            )));
        }
    }
    let keep = reached.last().copied().unwrap_or(0);
    if size > keep {
        let f = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| Error::io(path.display(), e))?;
        f.set_len(keep).map_err(|e| Error::io(path.display(), e))?;
    }
    Ok(())
}

/// Whether the file at `path` holds more than its first line (a newline before its last byte).
/// (A first line of 1 MB or more is no header: that counts as rows.)
fn holds_a_row(path: &Path) -> Result<bool> {
    use std::io::Read;
    const HEAD: u64 = 1 << 20;
    let mut buf = Vec::new();
    open_regular(path)?.take(HEAD).read_to_end(&mut buf).map_err(|e| Error::io(path.display(), e))?;
    Ok(match buf.iter().position(|&b| b == b'\n') {
        Some(i) => i + 1 < buf.len(),
        None => buf.len() as u64 == HEAD,
    })
}

/// The (length, checksum) lines of the seal `sp` of `path`, ascending; a last line cut as it
/// was written is left out, any other unreadable line is an error.
fn seal_marks(seal: &str, sp: &Path, path: &Path) -> Result<Vec<(u64, u64)>> {
    let mut marks: Vec<(u64, u64)> = Vec::new();
    let lines: Vec<&str> = seal.split_inclusive('\n').collect();
    for (i, l) in lines.iter().enumerate() {
        let parsed = l
            .strip_suffix('\n')
            .and_then(|l| l.split_once(' '))
            .and_then(|(n, h)| Some((n.parse::<u64>().ok()?, u64::from_str_radix(h, 16).ok()?)));
        match parsed {
            Some(m) if marks.last().is_none_or(|p| p.0 <= m.0) => marks.push(m),
            None if i + 1 == lines.len() && !l.ends_with('\n') => {}
            _ => {
                return Err(Error::invalid(
                    &path.display().to_string(),
                    format!("its seal {} is corrupt at line {}; rerun with --fresh", sp.display(), i + 1),
                ))
            }
        }
    }
    Ok(marks)
}

/// FNV-1a over the first `limit` bytes of `path`, streamed: ((bytes read, checksum), the
/// checksums at each of the ascending lengths `at`).
fn hash_prefix(path: &Path, limit: u64, at: &[u64]) -> Result<((u64, u64), Vec<u64>)> {
    use std::io::Read;
    let f = open_regular(path)?;
    let mut r = f.take(limit);
    let mut buf = vec![0u8; 1 << 20];
    let (mut len, mut hash) = (0u64, fnv_start());
    let mut got = Vec::with_capacity(at.len());
    let mut next = at.iter().peekable();
    // the checksums asked for at length 0, then after each step below
    while next.next_if(|&&n| n == 0).is_some() {
        got.push(hash);
    }
    loop {
        let k = match r.read(&mut buf) {
            Ok(k) => k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(Error::io(path.display(), e)),
        };
        if k == 0 {
            return Ok(((len, hash), got));
        }
        // up to the next length asked for, or the whole chunk
        let mut chunk = &buf[..k];
        while !chunk.is_empty() {
            let step = next.peek().map_or(chunk.len() as u64, |&&n| (n - len).min(chunk.len() as u64)) as usize;
            hash = crate::edmd::checkpoint::fnv1a64_on(hash, &chunk[..step]);
            len += step as u64;
            chunk = &chunk[step..];
            while next.next_if(|&&n| n == len).is_some() {
                got.push(hash);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("sbx-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn directory_and_empty_path_are_refused() {
        let d = dir("dir");
        assert!(check_target("--out", &d).is_err());
        assert!(check_target("--out", Path::new("")).is_err());
        std::fs::write(d.join("f"), b"x").unwrap();
        assert!(check_target("--out", &d.join("f/g")).is_err());
        assert_eq!(check_target("--out", &d.join("new")).unwrap(), Target::File);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_symbolic_link_stays_a_link() {
        let d = dir("link");
        std::fs::write(d.join("real.csv"), b"old").unwrap();
        std::os::unix::fs::symlink(d.join("real.csv"), d.join("link.csv")).unwrap();
        write_atomic(&d.join("link.csv"), b"new").unwrap();
        assert!(std::fs::symlink_metadata(d.join("link.csv")).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(d.join("real.csv")).unwrap(), b"new");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_dangling_link_gets_its_target_created() {
        let d = dir("dangling");
        std::fs::create_dir(d.join("sub")).unwrap();
        // relative to the link's directory, through a second link
        std::os::unix::fs::symlink("sub/real.csv", d.join("mid")).unwrap();
        std::os::unix::fs::symlink("mid", d.join("link.csv")).unwrap();
        assert_eq!(check_target("--out", &d.join("link.csv")).unwrap(), Target::File);
        write_atomic(&d.join("link.csv"), b"new").unwrap();
        assert!(std::fs::symlink_metadata(d.join("link.csv")).unwrap().file_type().is_symlink());
        assert!(std::fs::symlink_metadata(d.join("mid")).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(d.join("sub/real.csv")).unwrap(), b"new");
        assert!(!d.join("sub/real.csv.partial").exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_second_writer_is_refused_and_the_lock_file_goes() {
        let d = dir("lock");
        let p = d.join("o.csv");
        let l = lock(&p).unwrap();
        assert!(lock(&p).is_err());
        drop(l);
        assert!(!d.join("o.csv.lock").exists());
        let _again = lock(&p).unwrap();
        // one output directory, spelled four ways (a link to it among them), takes one lock,
        // beside it and not inside it
        let out = d.join("run");
        std::fs::create_dir_all(&out).unwrap();
        std::os::unix::fs::symlink(&out, d.join("alias")).unwrap();
        let held = lock(&out).unwrap();
        for other in [d.join("run/"), d.join("run/."), d.join("alias"), d.join("./run")] {
            let e = lock(&other).err().map(|e| e.to_string()).unwrap_or_default();
            assert!(e.contains("another run is writing this output"), "{}: {e}", other.display());
        }
        assert!(d.join("run.lock").exists() && !out.join(".lock").exists() && !out.join("..lock").exists());
        drop(held);
        assert!(!d.join("run.lock").exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn unfinished_sink_leaves_no_partial() {
        let d = dir("sink");
        let p = d.join("o.csv");
        {
            let mut s = Sink::open(Some(&p)).unwrap();
            writeln!(s.writer(), "a").unwrap();
        }
        assert!(!p.exists() && !partial_path(&p).exists());
        let mut s = Sink::open(Some(&p)).unwrap();
        writeln!(s.writer(), "a").unwrap();
        s.finish().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"a\n");
        assert!(!partial_path(&p).exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
