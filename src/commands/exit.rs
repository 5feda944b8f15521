//! hexnav's exit codes, decided by the kind of the error, never by its text.
//!
//! [`TABLE`] is the one place that says which code means what; `hexnav
//! --help` prints it, and `tests/cli.rs` walks every row.

use std::path::PathBuf;

use hexnav::core::CoreError;
#[cfg(any(feature = "sim", feature = "train"))]
use hexnav::formats::FormatError;

/// What a run's end says to the shell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// Done.
    Ok = 0,
    /// Any other failure (an output that cannot be written, a network
    /// error, a bug).
    Other = 1,
    /// A bad command line.
    Usage = 2,
    /// A bad input file (missing, unreadable, malformed or unfit), or a
    /// run that finished but skipped damaged input.
    Input = 3,
    /// Planning failed: start or goal off the map or occupied, no path.
    Planning = 4,
    /// Weights that do not load or do not fit the run.
    Weights = 5,
}

/// Every exit code with what it means, in order.
pub const TABLE: [(Exit, &str); 6] = [
    (Exit::Ok, "ok"),
    (Exit::Other, "other error (e.g. cannot write output)"),
    (Exit::Usage, "bad command line"),
    (
        Exit::Input,
        "bad input file (or finished, but skipped damaged input)",
    ),
    (
        Exit::Planning,
        "planning failed (start/goal off the map or occupied, no path)",
    ),
    (Exit::Weights, "weights do not fit the run"),
];

/// The errors the commands raise themselves (some only in commands behind
/// features).
#[derive(Debug, thiserror::Error)]
#[cfg_attr(not(all(feature = "sim", feature = "train")), allow(dead_code))]
pub enum CliError {
    /// A command-line value clap cannot check.
    #[error("{0}")]
    Usage(String),
    /// An input file that reads but does not fit, or skipped input.
    #[error("{0}")]
    Input(String),
    /// An input file that cannot be read.
    #[error("reading {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Recordings given as input (training walks) that cannot be read.
    #[error("reading {what}")]
    Recording {
        /// What they are.
        what: String,
        /// Why.
        #[source]
        source: hexnav::bag::BagError,
    },
    /// Weights that do not fit the run.
    #[error("{0}")]
    Weights(String),
    /// A start or goal that is not on the map.
    #[error("{0}")]
    OffMap(String),
}

impl CliError {
    fn exit(&self) -> Exit {
        match self {
            CliError::Usage(_) => Exit::Usage,
            CliError::Input(_) | CliError::Read { .. } | CliError::Recording { .. } => Exit::Input,
            CliError::Weights(_) => Exit::Weights,
            CliError::OffMap(_) => Exit::Planning,
        }
    }
}

/// The exit code of a failed run: that of the outermost error in the chain
/// whose kind has one; [`Exit::Other`] if none has.
pub fn exit_of(err: &anyhow::Error) -> Exit {
    err.chain().find_map(kind_of).unwrap_or(Exit::Other)
}

fn kind_of(cause: &(dyn std::error::Error + 'static)) -> Option<Exit> {
    if let Some(e) = cause.downcast_ref::<CliError>() {
        return Some(e.exit());
    }
    if let Some(e) = cause.downcast_ref::<CoreError>() {
        return Some(if e.is_weights() {
            Exit::Weights
        } else {
            Exit::Planning
        });
    }
    #[cfg(any(feature = "sim", feature = "train"))]
    if cause.is::<FormatError>() {
        return Some(Exit::Input);
    }
    None
}

/// `hexnav --help`'s closing lines.
pub fn help_text() -> String {
    let rows: Vec<String> = TABLE
        .iter()
        .map(|(code, what)| format!("{} {what}", *code as u8))
        .collect();
    format!("Exit codes: {}.", rows.join("; "))
}
