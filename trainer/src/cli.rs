//! What the two command-line tools (`mdn-train`, `driving-study`) share:
//! printing to a standard output that the reader may close, and the exit code.
//!
//! A closed standard output (`mdn-train export m.blob | head`) is a normal end
//! of a command, not an error: the command stops quietly with exit code 0.

use std::io::Write;
use std::process::ExitCode;

/// Writes `text` and a newline to standard output and flushes it.
///
/// # Errors
/// The write's [`std::io::Error`]: [`std::io::ErrorKind::BrokenPipe`] when the
/// reader has closed the pipe, which [`exit_code`] turns into a quiet success.
pub fn say(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}")?;
    Ok(out.flush()?)
}

/// Whether `e`, or an error it wraps, is a write to a closed pipe (including
/// one reported through the `csv` writer).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    let pipe = |io: &std::io::Error| io.kind() == std::io::ErrorKind::BrokenPipe;
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>().is_some_and(pipe)
            || c.downcast_ref::<csv::Error>().is_some_and(|c| matches!(c.kind(), csv::ErrorKind::Io(io) if pipe(io)))
    })
}

/// The exit code of a command's `result`: 0 on success and when standard
/// output was closed by its reader; otherwise the error (with its causes) on
/// standard error and 1. (Usage errors found by clap exit with 2 before a
/// command runs.)
pub fn exit_code(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_broken_pipe_is_found_through_wrappers() {
        let pipe = || std::io::Error::from(std::io::ErrorKind::BrokenPipe);
        assert!(is_broken_pipe(&anyhow::Error::new(pipe()).context("writing out.csv")));
        assert!(is_broken_pipe(&anyhow::Error::new(csv::Error::from(pipe()))));
        assert!(!is_broken_pipe(&anyhow::Error::new(std::io::Error::from(std::io::ErrorKind::NotFound))));
        assert!(!is_broken_pipe(&anyhow::anyhow!("Broken pipe")));
    }
}
