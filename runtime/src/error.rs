//! The one error of the `hawk` commands, by exit code: every command's failure is either bad
//! input (exit 2: the config, a flag or an output folder is wrong) or a runtime failure (exit
//! 3: the run, a process or writing the results failed). `hawk_launcher::cli::main` turns it into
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
    /// Exit 3, printing nothing: a run's agent whose failed decision its launcher reports
    /// (the fault file), so the user reads it once.
    #[error("{0:#}")]
    Told(anyhow::Error),
}

impl Failure {
    /// The process exit code of this failure: 2 bad input, 3 runtime failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Runtime(_) | Failure::Told(_) => 3,
        }
    }

    /// What `hawk` prints for it on stderr, after `hawk: `.
    pub fn headline(&self) -> &'static str {
        match self {
            Failure::BadInput(_) => "error",
            Failure::Runtime(_) | Failure::Told(_) => "runtime failure",
        }
    }

    /// Prints `hawk: error: …` or `hawk: runtime failure: …` (the whole chain of causes) and
    /// returns the exit code.
    pub fn report(&self) -> std::process::ExitCode {
        if !matches!(self, Failure::Told(_)) {
            eprintln!("hawk: {}: {self}", self.headline());
        }
        std::process::ExitCode::from(self.exit_code())
    }
}

/// The failure of a command that needs the zenoh transport, in a build without it: bad
/// input (exit 2), in one line that says how to build it in.
pub fn without_zenoh(command: &str) -> Failure {
    Failure::BadInput(anyhow::anyhow!(
        "{command} needs the zenoh transport, which this build of hawk leaves out; \
         build it in with `cargo build --release -p hawk --features zenoh`"
    ))
}

/// The one line of a run's own decision that failed (a user's layer raised, or answered NaN
/// or a wrong shape: `TransportError::AgentFailed`), if that is somewhere in `e`'s chain.
pub fn decision_fault(e: &anyhow::Error) -> Option<&str> {
    e.chain().find_map(
        |c| match c.downcast_ref::<hawk_bus::transport::TransportError>() {
            Some(hawk_bus::transport::TransportError::AgentFailed { reason, .. }) => {
                Some(reason.as_str())
            }
            _ => None,
        },
    )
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

    #[test]
    fn a_missing_zenoh_is_bad_input_saying_how_to_build_it_in() {
        let missing = without_zenoh("hawk world");
        assert_eq!(missing.exit_code(), 2);
        let text = missing.to_string();
        assert!(!text.contains('\n'), "{text}");
        assert!(
            text.starts_with("hawk world needs the zenoh transport"),
            "{text}"
        );
        assert!(
            text.contains("cargo build --release -p hawk --features zenoh"),
            "{text}"
        );
    }
}
