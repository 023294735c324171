//! Errors of the library, with the exit code the binary gives each.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: names the file, the key and what is allowed. Exit code 2.
    #[error("{file}: `{key}`: {message}")]
    Input { file: String, key: String, message: String },
    /// A run that went unstable. Exit code 3.
    #[error("unstable at step {step}: {cause}")]
    Unstable { step: u64, cause: String },
    /// A run stopped by a signal after a completed step, its outputs and
    /// checkpoint written. Exit code 128 + the signal (SIGINT 130, SIGTERM 143).
    #[error("interrupted by {} after step {step}", signal_name(*signal))]
    Interrupted { step: u64, signal: i32 },
    /// Reading or writing a file failed. Exit code 1.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// Anything else. Exit code 1.
    #[error("{0}")]
    Other(String),
}

impl Error {
    pub fn input(file: impl Into<String>, key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input { file: file.into(), key: key.into(), message: message.into() }
    }
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } => 2,
            Error::Unstable { .. } => 3,
            Error::Interrupted { signal, .. } => 128 + signal,
            Error::Io { .. } | Error::Other(_) => 1,
        }
    }
}

/// SIGINT, SIGTERM or `signal N`.
pub fn signal_name(sig: i32) -> String {
    match sig {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

pub type Result<T> = std::result::Result<T, Error>;
