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

/// Label `i` of a spec's list `list` of `what`s (curves, cases), `labels` all of them: it names
/// that entry's CSV rows, so it is non-empty, has no comma, quote or newline, and no earlier
/// entry has it.
pub fn check_label(list: &str, what: &str, labels: &[&str], i: usize) -> shallowbox::error::Result<()> {
    use shallowbox::error::Error;
    let label = labels[i];
    if label.is_empty() || label.contains([',', '\n', '"']) {
        return Err(Error::invalid(
            &format!("{list}[{i}].label"),
            "must be non-empty, without commas, quotes or newlines",
        ));
    }
    if let Some(j) = labels[..i].iter().position(|&o| o == label) {
        return Err(Error::invalid(
            &format!("{list}[{i}].label"),
            format!(
                "\"{label}\" is also {list}[{j}]'s: each {what} needs its own label (it names the {what}'s CSV rows)"
            ),
        ));
    }
    Ok(())
}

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
