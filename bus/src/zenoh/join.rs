//! Joining a run over zenoh: an agent asks the world's queryable `hawk/join/{i}` to fly UAV
//! i, and the world answers with the run — its id, size, the largest radio delay, and the
//! launcher's setup (the effective scenario and how to play it: nothing is copied to the
//! agent's host by hand) — or refuses it with the reason: another protocol version, an id
//! out of range or already taken, another run than the one the agent was started for.
//!
//! Both messages are JSON, so two builds of hawk can still read each other's protocol
//! version and refuse clearly instead of failing to decode.

use super::{join_key, open_client, zerr, Endpoint};
use crate::transport::TransportError;
use ::zenoh::Wait;
use hawk_model::msg::PROTOCOL_VERSION;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// What an agent sends with its join query.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JoinRequest {
    /// The agent's wire protocol version ([`PROTOCOL_VERSION`]).
    pub protocol: u32,
    /// The UAV it asks to fly.
    pub id: u32,
    /// The run it was started for, if any (`hawk run` passes its own; a hand-started agent
    /// joins whatever run the world plays).
    pub run: Option<String>,
    /// Its process id, and the host it runs on: the world SIGKILLs an agent of its own host
    /// for a scheduled kill, and tells a remote one to die.
    pub pid: u32,
    /// The agent's host name.
    pub host: String,
}

impl JoinRequest {
    /// A request of this build, from this process, for UAV `id` of `run` (any if None).
    pub fn new(id: u32, run: Option<String>, host: String) -> JoinRequest {
        JoinRequest {
            protocol: PROTOCOL_VERSION,
            id,
            run,
            pid: std::process::id(),
            host,
        }
    }
}

/// What the world answers an agent it admits.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Setup {
    /// The run's id: every key of the run is under `hawk/{run}`.
    pub run: String,
    /// The world's protocol version.
    pub protocol: u32,
    /// The run's number of agents.
    pub n_agents: usize,
    /// The largest delay (ticks) the radio gives a message.
    pub max_delay: u64,
    /// The launcher's description of the run (opaque to the transport).
    pub payload: String,
}

/// Why the world refused an agent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusal {
    /// The world's protocol version.
    pub protocol: u32,
    /// What was wrong, in words.
    pub reason: String,
}

/// An agent admitted to a run: its session (a client of the world) and the run.
pub struct Joined {
    /// The agent's zenoh session.
    pub session: ::zenoh::Session,
    /// The run, as the world described it.
    pub setup: Setup,
}

/// Why joining failed.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// The world could not be reached, or did not answer in time.
    #[error("{0}")]
    Unreachable(String),
    /// The world refused this agent (the reason is the world's).
    #[error("the world at {at} refused agent {id}: {reason}")]
    Refused {
        /// The world's endpoint.
        at: String,
        /// The agent's id.
        id: u32,
        /// The world's reason.
        reason: String,
    },
    /// The world speaks another protocol version.
    #[error(transparent)]
    Version(TransportError),
}

/// Joins the world at `world` as `request.id`, trying for at most `timeout` in all: the
/// world's endpoint may not be up yet, nor its queryable declared (a query nobody answers
/// is asked again every 100 ms).
pub fn join(
    world: &Endpoint,
    request: &JoinRequest,
    timeout: Duration,
) -> Result<Joined, JoinError> {
    let start = Instant::now();
    let session = open_client(world, timeout).map_err(|e| JoinError::Unreachable(e.to_string()))?;
    let body = serde_json::to_vec(request).map_err(|e| JoinError::Unreachable(e.to_string()))?;
    let refused = |reason: String| JoinError::Refused {
        at: world.to_string(),
        id: request.id,
        reason,
    };
    loop {
        let left = timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Err(JoinError::Unreachable(format!(
                "the world at {world} did not answer agent {}'s join within {timeout:?}",
                request.id
            )));
        }
        let replies = session
            .get(join_key(request.id))
            .payload(body.clone())
            .timeout(left.min(Duration::from_secs(2)))
            .wait()
            .map_err(|e| JoinError::Unreachable(zerr("asking to join", e).to_string()))?;
        let mut answered = None;
        while let Ok(reply) = replies.recv() {
            answered = Some(match reply.result() {
                Ok(sample) => Ok(sample.payload().to_bytes().to_vec()),
                Err(e) => Err(e.payload().to_bytes().to_vec()),
            });
        }
        match answered {
            None => std::thread::sleep(Duration::from_millis(100).min(left)),
            Some(Ok(bytes)) => {
                let setup: Setup = serde_json::from_slice(&bytes)
                    .map_err(|e| refused(format!("its answer is not a run description: {e}")))?;
                if setup.protocol != PROTOCOL_VERSION {
                    return Err(version(setup.protocol));
                }
                return Ok(Joined { session, setup });
            }
            Some(Err(bytes)) => {
                return Err(match serde_json::from_slice::<Refusal>(&bytes) {
                    Ok(r) if r.protocol != PROTOCOL_VERSION => version(r.protocol),
                    Ok(r) => refused(r.reason),
                    Err(_) => refused(String::from_utf8_lossy(&bytes).into_owned()),
                });
            }
        }
    }
}

fn version(found: u32) -> JoinError {
    JoinError::Version(TransportError::VersionMismatch {
        found,
        ours: PROTOCOL_VERSION,
    })
}

/// The world's register of who flies which UAV: answers join queries.
#[derive(Debug)]
pub(crate) struct Desk {
    pub(crate) setup: Setup,
    /// Per UAV, the request of the agent admitted for it.
    pub(crate) claimed: Vec<Option<JoinRequest>>,
    /// Why agents were refused, in order.
    pub(crate) refusals: Vec<String>,
}

impl Desk {
    pub(crate) fn new(setup: Setup) -> Desk {
        let n = setup.n_agents;
        Desk {
            setup,
            claimed: vec![None; n],
            refusals: Vec::new(),
        }
    }

    /// Admits `body` asked on the key of UAV `key_id`, or says why not. First come, first
    /// served: an id once given stays given for the run (a restarted agent cannot rejoin,
    /// as over iceoryx2).
    pub(crate) fn answer(&mut self, key_id: Option<u32>, body: &[u8]) -> Result<Setup, Refusal> {
        let refuse = |reason: String| Refusal {
            protocol: PROTOCOL_VERSION,
            reason,
        };
        let request: JoinRequest = serde_json::from_slice(body)
            .map_err(|e| refuse(format!("the join request is not readable: {e}")))?;
        if request.protocol != PROTOCOL_VERSION {
            return Err(refuse(format!(
                "protocol version mismatch: the agent speaks version {}, the world {PROTOCOL_VERSION}",
                request.protocol
            )));
        }
        if key_id != Some(request.id) {
            return Err(refuse("the request names another id than its key".into()));
        }
        if let Some(run) = &request.run {
            if *run != self.setup.run {
                return Err(refuse(format!(
                    "this world plays run {}, not run {run}",
                    self.setup.run
                )));
            }
        }
        let n = self.claimed.len();
        let Some(slot) = self.claimed.get_mut(request.id as usize) else {
            return Err(refuse(format!(
                "agent id {} is out of range: the run has {n} agents (ids 0..={})",
                request.id,
                n.saturating_sub(1)
            )));
        };
        if let Some(first) = slot {
            return Err(refuse(format!(
                "agent id {} is already taken (by process {} on {})",
                request.id, first.pid, first.host
            )));
        }
        *slot = Some(request);
        Ok(self.setup.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desk() -> Desk {
        Desk::new(Setup {
            run: "r1".into(),
            protocol: PROTOCOL_VERSION,
            n_agents: 2,
            max_delay: 0,
            payload: "{}".into(),
        })
    }

    fn ask(d: &mut Desk, key: u32, r: &JoinRequest) -> Result<Setup, Refusal> {
        d.answer(Some(key), &serde_json::to_vec(r).unwrap())
    }

    #[test]
    fn the_desk_admits_each_id_once_and_says_why_not() {
        let mut d = desk();
        let a = JoinRequest::new(0, None, "h".into());
        assert_eq!(ask(&mut d, 0, &a).unwrap().run, "r1");
        let again = ask(&mut d, 0, &a).unwrap_err();
        assert!(again.reason.contains("already taken"), "{again:?}");
        let mine = JoinRequest::new(1, Some("r1".into()), "h".into());
        assert!(ask(&mut d, 1, &mine).is_ok());
        let other_run = JoinRequest::new(1, Some("r2".into()), "h".into());
        assert!(ask(&mut d, 1, &other_run)
            .unwrap_err()
            .reason
            .contains("not run r2"));
        let far = JoinRequest::new(5, None, "h".into());
        assert!(ask(&mut d, 5, &far)
            .unwrap_err()
            .reason
            .contains("out of range"));
        let mut old = JoinRequest::new(1, None, "h".into());
        old.protocol += 1;
        assert!(ask(&mut desk(), 1, &old)
            .unwrap_err()
            .reason
            .contains("protocol version mismatch"));
        assert!(ask(&mut desk(), 0, &far)
            .unwrap_err()
            .reason
            .contains("another id"));
        assert!(desk().answer(Some(0), b"\xff").is_err());
    }
}
