//! Command-line interface: raw flags (clap) → validated configuration → command.
pub mod args;
pub mod bifurcation;
pub mod classify;
pub mod continuation;
pub mod edmd;
pub mod map;
pub mod merge;
pub mod orbit;
pub mod sweep;
pub mod trace;
pub mod validate;

/// A rayon pool with `threads` workers (default: all cores).
pub fn thread_pool(threads: Option<usize>) -> shallowbox::error::Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 || n > 1024 {
            return Err(shallowbox::error::Error::range("--threads", n, "[1, 1024]"));
        }
        b = b.num_threads(n);
    }
    b.build().map_err(|e| shallowbox::error::Error::invalid("--threads", e.to_string()))
}
