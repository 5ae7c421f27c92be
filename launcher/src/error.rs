//! The one error of the `hawk` commands, by exit code: every command's failure is either bad
//! input (exit 2: the config, a flag or an output folder is wrong) or a runtime failure (exit
//! 3: the run, a process or writing the results failed). [`crate::cli::main`] turns it into
//! the exit code and the message once; exit 0 (success) and 1 (mission failed) are the
//! commands' `Ok` values.
//!
//! Call sites say which kind a failure is with [`Classify`]: `load(..).bad_input()?`,
//! `play(..).runtime()?`.

/// A failed command, by exit code.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// Exit 2: the config, a flag or the output folder is wrong.
    #[error("{0:#}")]
    BadInput(anyhow::Error),
    /// Exit 3: the run itself (a process, a run of a campaign, writing the results) failed.
    #[error("{0:#}")]
    Runtime(anyhow::Error),
}

impl Failure {
    /// The process exit code of this failure: 2 bad input, 3 runtime failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Runtime(_) => 3,
        }
    }

    /// What `hawk` prints for it on stderr, after `hawk: `.
    pub fn headline(&self) -> &'static str {
        match self {
            Failure::BadInput(_) => "error",
            Failure::Runtime(_) => "runtime failure",
        }
    }

    /// Prints `hawk: error: …` or `hawk: runtime failure: …` (the whole chain of causes) and
    /// returns the exit code.
    pub fn report(&self) -> std::process::ExitCode {
        eprintln!("hawk: {}: {self}", self.headline());
        std::process::ExitCode::from(self.exit_code())
    }
}

/// Says which kind of [`Failure`] an error is, at the call site.
pub trait Classify<T> {
    /// The error, if any, as [`Failure::BadInput`].
    fn bad_input(self) -> Result<T, Failure>;
    /// The error, if any, as [`Failure::Runtime`].
    fn runtime(self) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> Classify<T> for Result<T, E> {
    fn bad_input(self) -> Result<T, Failure> {
        self.map_err(|e| Failure::BadInput(e.into()))
    }
    fn runtime(self) -> Result<T, Failure> {
        self.map_err(|e| Failure::Runtime(e.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_has_its_exit_code_and_prints_every_cause() {
        let e: Result<(), _> = Err(anyhow::anyhow!("inner")).map_err(|e| e.context("outer"));
        let bad = e.bad_input().unwrap_err();
        assert_eq!(bad.exit_code(), 2);
        assert_eq!(bad.to_string(), "outer: inner");
        let io: Result<(), std::io::Error> = Err(std::io::Error::other("disk"));
        let run = io.runtime().unwrap_err();
        assert_eq!(run.exit_code(), 3);
        assert_eq!(run.headline(), "runtime failure");
    }
}
