//! hawk's own warnings on stderr: a lockstep tick whose deadline passed without an agent's
//! report, an agent the world refused, a stale run's files swept. `HAWK_LOG` sets what is
//! shown, as a list of targets and levels (`info`, `hawk_engine=debug`, `hawk=info,zenoh=warn`);
//! unset, hawk's own crates at `warn` and none of their dependencies' messages.

use std::str::FromStr;
use tracing_subscriber::filter::Targets;
use tracing_subscriber::prelude::*;

/// The environment variable that sets the levels.
pub const VAR: &str = "HAWK_LOG";

/// What `value` (of [`VAR`], if set) shows; a value that is not a list of levels is bad input.
pub fn filter(value: Option<&str>) -> anyhow::Result<Targets> {
    match value {
        None => Ok(Targets::new().with_target("hawk", tracing::Level::WARN)),
        Some(v) => Targets::from_str(v).map_err(|e| {
            anyhow::anyhow!(
                "{VAR}={v:?}: {e} (a level, or targets with levels: `warn`, \
                 `hawk_engine=debug,zenoh=warn`)"
            )
        }),
    }
}

/// Sends this process's messages to stderr, filtered by [`VAR`]; a second call keeps the
/// first subscriber.
pub fn init() -> anyhow::Result<()> {
    let value = std::env::var(VAR).ok();
    let targets = filter(value.as_deref())?;
    let _ = tracing_subscriber::registry()
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
        .with(targets)
        .try_init();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing::Level;

    #[test]
    fn unset_it_shows_hawks_warnings_and_a_bad_value_is_named() {
        let quiet = filter(None).unwrap();
        let shows = |t: &Targets, target: &str, level| t.would_enable(target, &level);
        assert!(shows(&quiet, "hawk_engine::lockstep", Level::WARN));
        assert!(!shows(&quiet, "hawk_engine::lockstep", Level::INFO));
        assert!(!shows(&quiet, "zenoh::net::runtime", Level::WARN));
        let chatty = filter(Some("hawk=info,zenoh=warn")).unwrap();
        assert!(shows(&chatty, "hawk_runtime::stale", Level::INFO));
        assert!(shows(&chatty, "zenoh::net::runtime", Level::WARN));
        let err = filter(Some("hawk=loud")).unwrap_err().to_string();
        assert!(err.starts_with("HAWK_LOG=\"hawk=loud\": "), "{err}");
    }
}
