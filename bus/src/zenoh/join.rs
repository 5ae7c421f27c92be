//! Joining a run over zenoh: an agent asks the world's queryable `hawk/join/{i}` to fly UAV
//! i, and the world answers with the run — its id, size, the largest radio delay, and the
//! launcher's setup (the effective scenario and how to play it: nothing is copied to the
//! agent's host by hand) — or refuses it with the reason: another protocol version, an id
//! out of range or already taken, another run than the one the agent was started for.
//!
//! Both messages are JSON, so two builds of hawk can still read each other's protocol
//! version and refuse clearly instead of failing to decode.
//!
//! A run with a key ([`super::auth`]) takes two rounds: the world answers a first request
//! with a challenge, the agent asks again with the challenge and a proof of the key over its
//! whole request, and the world's answer carries a proof over the agent's nonce. A challenge
//! is good for one request; an answer without a valid proof is not the world's and is not
//! believed.

use super::auth::{nonce, RunKey};
use super::{join_key, open_client, zerr, Endpoint, Link};
use crate::transport::TransportError;
use ::zenoh::Wait;
use hawk_model::msg::PROTOCOL_VERSION;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Challenges the world keeps outstanding at most: an agent answers its own within a round
/// trip, so only a flood of strangers' requests could push one out (its agent then asks
/// again).
const CHALLENGES: usize = 1024;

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
    /// A fresh random number: the world's answer proves the key over it.
    #[serde(default)]
    pub nonce: String,
    /// The world's challenge this request answers (a run with a key).
    #[serde(default)]
    pub challenge: Option<String>,
    /// The proof of the run's key over the challenge and the rest of this request.
    #[serde(default)]
    pub proof: Option<String>,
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
            nonce: nonce(),
            challenge: None,
            proof: None,
        }
    }

    /// The bytes a proof covers: the request without its proof.
    fn unproved(&self) -> Vec<u8> {
        let bare = JoinRequest {
            proof: None,
            ..self.clone()
        };
        serde_json::to_vec(&bare).unwrap_or_default()
    }

    /// This request answering `challenge`, with its proof under `key`.
    fn proved(&self, challenge: String, key: &RunKey) -> JoinRequest {
        let mut asked = JoinRequest {
            challenge: Some(challenge),
            proof: None,
            ..self.clone()
        };
        asked.proof = Some(key.prove(JOIN, &[&asked.unproved()]));
        asked
    }
}

/// What a join request's proof is labelled with.
const JOIN: &str = "hawk join";
/// What an answer's proof is labelled with.
const SETUP: &str = "hawk setup";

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
    /// The proof of the run's key over the asking agent's nonce and the rest of this
    /// answer (a run with a key).
    #[serde(default)]
    pub proof: Option<String>,
}

impl Setup {
    /// The bytes a proof covers, with the agent's nonce.
    fn unproved(&self) -> Vec<u8> {
        let bare = Setup {
            proof: None,
            ..self.clone()
        };
        serde_json::to_vec(&bare).unwrap_or_default()
    }

    /// Whether this answer proves `key` over `nonce`.
    fn proves(&self, key: &RunKey, nonce: &str) -> bool {
        self.proof
            .as_deref()
            .is_some_and(|p| key.verifies(p, SETUP, &[nonce.as_bytes(), &self.unproved()]))
    }
}

/// Why the world refused an agent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusal {
    /// The world's protocol version.
    pub protocol: u32,
    /// What was wrong, in words.
    pub reason: String,
    /// Not a refusal but the first half of a keyed join: ask again answering this.
    #[serde(default)]
    pub challenge: Option<String>,
    /// The world's counter of a join refused for want of the key (none for other refusals).
    #[serde(skip)]
    pub(crate) cause: Option<&'static str>,
}

impl Refusal {
    /// A refusal of this build for `reason`.
    fn new(reason: impl Into<String>) -> Refusal {
        Refusal {
            protocol: PROTOCOL_VERSION,
            reason: reason.into(),
            challenge: None,
            cause: None,
        }
    }
}

/// An agent admitted to a run: its session (a client of the world) and the run.
pub struct Joined {
    /// The agent's zenoh session.
    pub session: ::zenoh::Session,
    /// The run, as the world described it.
    pub setup: Setup,
    /// The nonce the agent joined with: its presence token is made from it.
    pub nonce: String,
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

/// Joins the world at `world` as `request.id` with `link`'s lease and key, trying for at
/// most `timeout` in all: the world's endpoint may not be up yet, nor its queryable declared
/// (a query nobody answers is asked again every 100 ms).
pub fn join(
    world: &Endpoint,
    request: &JoinRequest,
    timeout: Duration,
    link: &Link,
) -> Result<Joined, JoinError> {
    let start = Instant::now();
    let session =
        open_client(world, timeout, link).map_err(|e| JoinError::Unreachable(e.to_string()))?;
    let refused = |reason: String| JoinError::Refused {
        at: world.to_string(),
        id: request.id,
        reason,
    };
    let mut asking = request.clone();
    loop {
        let left = timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Err(JoinError::Unreachable(format!(
                "the world at {world} did not answer agent {}'s join within {timeout:?}",
                request.id
            )));
        }
        let body =
            serde_json::to_vec(&asking).map_err(|e| JoinError::Unreachable(e.to_string()))?;
        let replies = session
            .get(join_key(request.id))
            .payload(body)
            .timeout(left.min(Duration::from_secs(2)))
            .wait()
            .map_err(|e| JoinError::Unreachable(zerr("asking to join", e).to_string()))?;
        let mut answered = None;
        while let Ok(reply) = replies.recv() {
            let answer = match reply.result() {
                Ok(sample) => Ok(sample.payload().to_bytes().to_vec()),
                Err(e) => Err(e.payload().to_bytes().to_vec()),
            };
            // With a key, the answer the world proved wins over any other (a stranger's
            // queryable on the same key may answer too).
            let proved = match (&answer, &link.key) {
                (Ok(bytes), Some(key)) => serde_json::from_slice::<Setup>(bytes)
                    .is_ok_and(|s| s.proves(key, &asking.nonce)),
                _ => false,
            };
            if proved || answered.is_none() {
                answered = Some(answer);
            }
            if proved {
                break;
            }
        }
        match answered {
            None => std::thread::sleep(Duration::from_millis(100).min(left)),
            Some(Ok(bytes)) => {
                let setup: Setup = serde_json::from_slice(&bytes)
                    .map_err(|e| refused(format!("its answer is not a run description: {e}")))?;
                if setup.protocol != PROTOCOL_VERSION {
                    return Err(version(setup.protocol));
                }
                match &link.key {
                    Some(_) if setup.proof.is_none() => {
                        return Err(refused(
                            "the world plays without a key, but this agent was given one; \
                             start the world with the same key (or the agent without one)"
                                .into(),
                        ))
                    }
                    Some(key) if !setup.proves(key, &asking.nonce) => {
                        return Err(refused(
                            "its answer does not prove the run's key: not the world's, or \
                             the world has another key"
                                .into(),
                        ))
                    }
                    _ => {}
                }
                return Ok(Joined {
                    session,
                    setup,
                    nonce: asking.nonce.clone(),
                });
            }
            Some(Err(bytes)) => {
                let refusal = match serde_json::from_slice::<Refusal>(&bytes) {
                    Ok(r) if r.protocol != PROTOCOL_VERSION => return Err(version(r.protocol)),
                    Ok(r) => r,
                    Err(_) => return Err(refused(String::from_utf8_lossy(&bytes).into_owned())),
                };
                match (refusal.challenge, &link.key) {
                    (Some(challenge), Some(key)) if asking.challenge.is_none() => {
                        asking = request.proved(challenge, key);
                    }
                    (Some(_), Some(_)) => {
                        return Err(refused(
                            "the world asked again after the key's proof: it has another key"
                                .into(),
                        ))
                    }
                    (Some(_), None) => {
                        return Err(refused(format!(
                            "this run needs the run's key: give the agent the world's key \
                             with --key-file FILE or in {}",
                            super::KEY_ENV
                        )))
                    }
                    (None, _) => return Err(refused(refusal.reason)),
                }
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
    /// The run's key: a join must prove it.
    key: Option<RunKey>,
    /// The challenges handed out and not yet answered, oldest first.
    challenges: VecDeque<String>,
    /// Per UAV, the request of the agent admitted for it.
    pub(crate) claimed: Vec<Option<JoinRequest>>,
    /// Why agents were refused, in order.
    pub(crate) refusals: Vec<String>,
}

impl Desk {
    pub(crate) fn new(setup: Setup, key: Option<RunKey>) -> Desk {
        let n = setup.n_agents;
        Desk {
            setup,
            key,
            challenges: VecDeque::new(),
            claimed: vec![None; n],
            refusals: Vec::new(),
        }
    }

    /// Admits `body` asked on the key of UAV `key_id`, or says why not. First come, first
    /// served: an id once given stays given for the run (a restarted agent cannot rejoin,
    /// as over iceoryx2).
    pub(crate) fn answer(&mut self, key_id: Option<u32>, body: &[u8]) -> Result<Setup, Refusal> {
        let refuse = Refusal::new;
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
        self.check_proof(&request)?;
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
        let nonce = request.nonce.clone();
        *slot = Some(request);
        let mut setup = self.setup.clone();
        if let Some(key) = &self.key {
            setup.proof = Some(key.prove(SETUP, &[nonce.as_bytes(), &setup.unproved()]));
        }
        Ok(setup)
    }

    /// With a key: a request without a challenge gets one; a request must answer a challenge
    /// still outstanding (each is good once) with a proof of the key.
    fn check_proof(&mut self, request: &JoinRequest) -> Result<(), Refusal> {
        let Some(key) = &self.key else {
            return Ok(());
        };
        let refuse = |reason: &str, cause| Refusal {
            cause: Some(cause),
            ..Refusal::new(reason)
        };
        let Some(challenge) = &request.challenge else {
            let fresh = nonce();
            if self.challenges.len() == CHALLENGES {
                self.challenges.pop_front();
            }
            self.challenges.push_back(fresh.clone());
            return Err(Refusal {
                challenge: Some(fresh),
                ..Refusal::new("this run needs the run's key")
            });
        };
        let Some(at) = self.challenges.iter().position(|c| c == challenge) else {
            return Err(refuse(
                "the join answers no challenge of this world (replayed, or too old)",
                "join_replayed",
            ));
        };
        self.challenges.remove(at);
        let proved = request
            .proof
            .as_deref()
            .is_some_and(|p| key.verifies(p, JOIN, &[&request.unproved()]));
        if !proved {
            return Err(refuse(
                "the agent's key is not this run's",
                "join_unauthenticated",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> Setup {
        Setup {
            run: "r1".into(),
            protocol: PROTOCOL_VERSION,
            n_agents: 2,
            max_delay: 0,
            payload: "{}".into(),
            proof: None,
        }
    }

    fn desk() -> Desk {
        Desk::new(setup(), None)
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

    fn key(text: &str) -> RunKey {
        RunKey::from_bytes(text.as_bytes(), "test").unwrap()
    }

    fn challenge_of(r: Result<Setup, Refusal>) -> String {
        let refusal = r.unwrap_err();
        assert!(refusal.cause.is_none(), "a challenge is no refusal");
        refusal.challenge.expect("a challenge")
    }

    #[test]
    fn a_keyed_desk_admits_only_a_fresh_proof_of_its_key() {
        let run_key = key("0123456789abcdef-run");
        let mut d = Desk::new(setup(), Some(run_key.clone()));
        let plain = JoinRequest::new(0, None, "h".into());
        let c = challenge_of(ask(&mut d, 0, &plain));
        // Wrong key, then the right key over a challenge already spent.
        let wrong = plain.proved(c.clone(), &key("0123456789abcdef-bad"));
        let refusal = ask(&mut d, 0, &wrong).unwrap_err();
        assert_eq!(refusal.cause, Some("join_unauthenticated"), "{refusal:?}");
        let spent = plain.proved(c, &run_key);
        assert_eq!(
            ask(&mut d, 0, &spent).unwrap_err().cause,
            Some("join_replayed")
        );
        // A proof made for one request does not carry over to another id.
        let c = challenge_of(ask(&mut d, 0, &plain));
        let mut moved = plain.proved(c, &run_key);
        moved.id = 1;
        assert_eq!(
            ask(&mut d, 1, &moved).unwrap_err().cause,
            Some("join_unauthenticated")
        );
        // The real thing, and its answer proves the key over the agent's nonce.
        let c = challenge_of(ask(&mut d, 0, &plain));
        let answer = ask(&mut d, 0, &plain.proved(c, &run_key)).unwrap();
        assert!(answer.proves(&run_key, &plain.nonce));
        assert!(!answer.proves(&run_key, "another nonce"));
        assert!(!answer.proves(&key("0123456789abcdef-bad"), &plain.nonce));
        assert_eq!(d.claimed[0].as_ref().map(|r| r.id), Some(0));
    }
}
