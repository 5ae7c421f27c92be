//! What every process transport shares, whichever carries the frames: the name of a run, the
//! largest swarm a run may have, and the rule that an agent speaks only as itself.

use crate::transport::TransportError;
use hawk_model::msg::{AgentFinal, AgentReport, PeerMessage};
use std::fmt;
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};

/// Longest run id accepted: iceoryx2 prefixes every file name with it, zenoh every key, and
/// file names are limited to 255 bytes.
pub const MAX_RUN_ID: usize = 48;

/// Most agents a run may have. The CBBA tables of a peer message grow with N (21 bytes per
/// agent); at this N a radio frame is ~21 KiB, well inside the codec's 1 MiB, and the
/// iceoryx2 sample sizes are proven up to it.
pub const MAX_AGENTS: usize = 1024;

/// The name of one run, passed to every process of the run.
///
/// Only ASCII letters, digits, `-` and `_`, so it is a valid file-name prefix and key chunk
/// everywhere.
///
/// ```
/// use hawk_bus::run::RunId;
/// let run: RunId = "paper-4_1".parse().unwrap();
/// assert_eq!(run.as_str(), "paper-4_1");
/// assert!("a/b".parse::<RunId>().is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

impl RunId {
    /// A run id as given (e.g. passed to a child process); refused unless it is 1 to
    /// [`MAX_RUN_ID`] characters of `[A-Za-z0-9_-]`.
    pub fn new(id: &str) -> Result<Self, TransportError> {
        let ok = !id.is_empty()
            && id.len() <= MAX_RUN_ID
            && id
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
        if ok {
            Ok(RunId(id.to_owned()))
        } else {
            Err(TransportError::InvalidRunId {
                id: id.to_owned(),
                max: MAX_RUN_ID,
            })
        }
    }

    /// A fresh id, unique on this machine: `label`, the process id, the wall clock and a
    /// per-process counter (so threads of one process starting together still differ).
    pub fn unique(label: &str) -> Self {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let clean: String = label
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
            .take(16)
            .collect();
        RunId(format!(
            "{clean}-{}-{:x}-{n}",
            std::process::id(),
            nanos & 0xffff_ffff_ffff
        ))
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for RunId {
    type Err = TransportError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RunId::new(s)
    }
}

/// An agent count a process transport can carry: every service needs ≥ 1 port, and the
/// frame bounds are proven up to [`MAX_AGENTS`].
pub fn check_n(n_agents: usize) -> Result<(), TransportError> {
    if n_agents == 0 || n_agents > MAX_AGENTS {
        return Err(TransportError::AgentCount {
            n: n_agents,
            max: MAX_AGENTS,
        });
    }
    Ok(())
}

/// An agent id the run has.
#[cfg_attr(not(any(feature = "iceoryx2", feature = "zenoh")), allow(dead_code))]
pub(crate) fn check_id(id: u32, n_agents: usize) -> Result<(), TransportError> {
    if id as usize >= n_agents {
        return Err(TransportError::NoAgent { id, n_agents });
    }
    Ok(())
}

/// One of an agent's own publishing channels (for the raw sends of the floor and the tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OwnService {
    /// The agent's radio, which its peers hear.
    Radio,
    /// The agent's reports, which the world collects.
    Report,
}

/// An agent process sends only as itself: its report and its peer message must carry its
/// own id (checked by every process transport before anything goes out).
#[cfg_attr(not(any(feature = "iceoryx2", feature = "zenoh")), allow(dead_code))]
pub(crate) fn own_messages(
    id: u32,
    report: &AgentReport,
    peer: &PeerMessage,
) -> Result<(), TransportError> {
    for claimed in [report.agent, peer.sender] {
        if claimed != id {
            return Err(TransportError::NotOwn { id, claimed });
        }
    }
    Ok(())
}

/// [`own_messages`] for the end-of-run account.
#[cfg_attr(not(any(feature = "iceoryx2", feature = "zenoh")), allow(dead_code))]
pub(crate) fn own_account(id: u32, account: &AgentFinal) -> Result<(), TransportError> {
    if account.agent != id {
        return Err(TransportError::NotOwn {
            id,
            claimed: account.agent,
        });
    }
    Ok(())
}

/// Radio messages kept per sender: every transport keeps each sender's last `max_delay + 2`
/// (`hawk_model::scenario::MAX_DELAY_TICKS`) — in lockstep one is in flight, one more absorbs a
/// sender's message of tick k+1 that lands before the receiver drained the one of tick k. An
/// agent the world stalls drains nothing meanwhile, and the tick it resumes with may deliver
/// messages sent up to `max_delay + 1` ticks before: with 2 alone they would be overwritten,
/// and a stalled run with delays would not replay the in-process one.
#[cfg_attr(not(any(feature = "iceoryx2", feature = "zenoh")), allow(dead_code))]
pub(crate) fn radio_buffer(max_delay: u64) -> usize {
    2usize.saturating_add(usize::try_from(max_delay).unwrap_or(usize::MAX))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_ids_are_validated() {
        assert!(RunId::new("paper-4_1").is_ok());
        assert!(RunId::new("").is_err());
        assert!(RunId::new("a/b").is_err());
        assert!(RunId::new("a b").is_err());
        assert!(RunId::new(&"x".repeat(MAX_RUN_ID)).is_ok());
        assert!(matches!(
            RunId::new(&"x".repeat(MAX_RUN_ID + 1)),
            Err(TransportError::InvalidRunId { .. })
        ));
    }

    #[test]
    fn unique_ids_differ_and_parse() {
        let a = RunId::unique("t");
        let b = RunId::unique("t");
        assert_ne!(a, b);
        assert_eq!(a.as_str().parse::<RunId>().unwrap(), a);
        assert!(RunId::unique("a label / with spaces!").as_str().len() <= MAX_RUN_ID);
    }

    #[test]
    fn agent_counts_and_ids_are_bounded() {
        assert!(matches!(
            check_n(0),
            Err(TransportError::AgentCount { n: 0, .. })
        ));
        assert!(check_n(1).is_ok() && check_n(MAX_AGENTS).is_ok());
        assert!(check_n(MAX_AGENTS + 1).is_err());
        assert!(check_id(5, 6).is_ok());
        assert!(matches!(
            check_id(6, 6),
            Err(TransportError::NoAgent { id: 6, n_agents: 6 })
        ));
    }

    #[test]
    fn an_agent_speaks_only_as_itself() {
        let report = AgentReport {
            agent: 2,
            tick: 0,
            telemetry: Default::default(),
            next: hawk_model::msg::StateMsg {
                pos: [0.0; 3],
                speed: 1.0,
                chi: 0.0,
                gamma: 0.0,
            },
        };
        let peer = PeerMessage {
            sender: 2,
            ..PeerMessage::default()
        };
        assert!(own_messages(2, &report, &peer).is_ok());
        assert!(matches!(
            own_messages(3, &report, &peer),
            Err(TransportError::NotOwn { id: 3, claimed: 2 })
        ));
        let forged = PeerMessage {
            sender: 4,
            ..PeerMessage::default()
        };
        assert!(matches!(
            own_messages(2, &report, &forged),
            Err(TransportError::NotOwn { id: 2, claimed: 4 })
        ));
    }
}
