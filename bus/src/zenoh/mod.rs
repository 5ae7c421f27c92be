//! The zenoh transport: the world and every agent in their own process, on one host or many,
//! lockstep (ARCHITECTURE.md, "One tick"), over TCP.
//!
//! Topology: a star. The world's session is a zenoh **router** listening on one endpoint
//! (`hawk world --listen tcp/ADDR:PORT`, loopback unless asked otherwise); every agent is a
//! zenoh **client** of it (`hawk agent --connect tcp/ADDR:PORT`). Agents need no route to
//! each other, only to the world's host, and no multicast scouting is used: every session
//! is opened with explicit endpoints.
//!
//! Key expressions of a run, all under `hawk/{run}` (two runs never hear each other):
//!
//! | key | publisher | subscriber |
//! |---|---|---|
//! | `hawk/join/{i}` (queryable, before the run is known) | agent i asks | world answers |
//! | `hawk/{run}/tick/{i}` | world | agent i |
//! | `hawk/{run}/report/{i}` | agent i | world (`report/*`) |
//! | `hawk/{run}/radio/{i}` | agent i | every agent (`radio/*`) |
//! | `hawk/{run}/end` | world (the ticks are over) | every agent |
//! | `hawk/{run}/kill/{i}` | world (a scheduled kill of a remote agent) | agent i |
//! | `hawk/{run}/alive/world`, `…/alive/agent/{i}/{tag}` (liveliness tokens) | each process | world, agents |
//!
//! Limited communication stays real, exactly as over iceoryx2: every agent hears every
//! peer's radio frame, keeps it undecoded, and is handed only those its tick's
//! `deliver_from` / `late` list — what the world's radio medium delivered.
//!
//! Why radio frames never race the ticks: an agent publishes its peer message before its
//! report, on one link to the router, and all data goes at one priority and reliably, so
//! the router forwards peer j's frame of tick k to agent i before the world (in the router's
//! process) has j's report of tick k — and tick k+1 to agent i, published after every
//! report of tick k, follows it down the same link. Publishers block rather than drop when
//! a link's queue is full (zenoh drops by default), so no frame is ever lost in between.
//!
//! Presence: the world and every joined agent hold a liveliness token. A process that dies
//! takes its TCP connection, and with it its token, along: the world learns of a lost agent
//! at once (besides the missed reports), and agents learn that the world is gone and exit.
//! Anyone on the router can declare a token, so an agent's ends in a tag of the run's key over
//! its key expression and the agent's join nonce (`auth::Sealing::presence_tag`); the world
//! believes only the token of the agent that joined as i and counts any other.
//!
//! A lost host or link ([`Link`]): a side that hears nothing from the other for the lease
//! (1.5 s) closes the link — the world then stops waiting for that link's agents, whose UAVs
//! are lost by the missed-ticks rule as a killed agent's; an agent exits, the world being
//! gone. And a frame that finds a link's queue full waits at most half the lease (less under
//! a shorter tick deadline) before that link is closed: a dead link can hold the world, or
//! the router's forwarding of the live agents' radio, for that long and no longer. A link
//! that drops for less than the lease and comes back loses nothing (TCP resends what was
//! queued), so in lockstep the run's bytes are those of a run without the drop. An agent
//! whose link was closed is not taken back: its UAV stays lost (its presence once gone, the
//! world gives it no more ticks), and the agent itself, its world gone, exits. Only an agent
//! whose link stayed up and that answers again, as after a stall, is re-admitted by the
//! world's missed-ticks rule.
//!
//! Who may speak ([`auth`]): with the run's key every frame is tagged and every join proves
//! the key; a frame whose tag does not verify is rejected and counted. Without a key (the
//! world on loopback only) frames are checked for consistency (the key's sender is the
//! payload's), not authenticated.
//!
//! Without the `zenoh` feature only [`Endpoint`] is here, so the command line still parses
//! and checks the endpoints it names.

#[cfg(feature = "zenoh")]
pub mod agent;
#[cfg(feature = "zenoh")]
pub mod auth;
#[cfg(feature = "zenoh")]
pub mod bare;
#[cfg(feature = "zenoh")]
pub mod join;
#[cfg(feature = "zenoh")]
pub mod world;

/// zenoh itself, for tools and tests that speak to a run's router as a session of their own
/// (the multi-host tests' stranger).
#[cfg(feature = "zenoh")]
pub use ::zenoh as backend;
#[cfg(feature = "zenoh")]
pub use agent::ZenohAgent;
#[cfg(feature = "zenoh")]
pub use auth::{KeyError, RunKey, KEY_ENV};
#[cfg(feature = "zenoh")]
pub use join::{join, JoinError, JoinRequest, Joined, Setup};
#[cfg(feature = "zenoh")]
pub use world::{Killer, ZenohWorld};

#[cfg(feature = "zenoh")]
use crate::transport::TransportError;
#[cfg(feature = "zenoh")]
use ::zenoh::qos::CongestionControl;
#[cfg(feature = "zenoh")]
use ::zenoh::sample::Locality;
#[cfg(feature = "zenoh")]
use ::zenoh::Wait;
use std::fmt;
use std::net::{IpAddr, ToSocketAddrs};
#[cfg(feature = "zenoh")]
use std::time::Duration;

/// Where `hawk world` listens when not told: loopback, zenoh's usual port.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

#[cfg(feature = "zenoh")]
/// How a hawk session treats its links, and the run's key: what the world and its agents
/// are opened with.
#[derive(Debug, Clone)]
pub struct Link {
    /// The lease this side announces: the other side closes the link after hearing nothing
    /// from it for this long (keep-alives go every quarter of it).
    pub lease: Duration,
    /// The longest a frame waits for room in a link's queue before the link is closed.
    pub block: Duration,
    /// The run's key: frames sealed and joins proved ([`auth`]); None on loopback only.
    pub key: Option<RunKey>,
}

#[cfg(feature = "zenoh")]
impl Link {
    /// The lease both sides announce. An agent must see its world gone within 2 s of its
    /// host's loss: 1.5 s of silence, then at most [`agent::WATCH`] until it looks. A drop
    /// shorter than it costs nothing: TCP resends after 0.2, 0.6, 1.4 s of silence, each
    /// inside the lease.
    pub const LEASE: Duration = Duration::from_millis(1500);

    /// The links of a run with this key (or none).
    pub fn new(key: Option<RunKey>) -> Link {
        Link {
            lease: Link::LEASE,
            block: Link::LEASE / 2,
            key,
        }
    }

    /// The same, for a world whose tick deadline is `deadline`: a full queue holds it at most
    /// half of that too, so that the live agents' reports, forwarded by the same router,
    /// still arrive within the tick's deadline.
    pub fn within(mut self, deadline: Duration) -> Link {
        if !deadline.is_zero() {
            self.block = self.block.min(deadline / 2).max(Duration::from_millis(1));
        }
        self
    }
}

/// A TCP endpoint `tcp/HOST:PORT`, checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    host: String,
    port: u16,
}

impl Endpoint {
    /// Parses `tcp/HOST:PORT` (HOST a name, an IPv4 address or a bracketed IPv6 one).
    pub fn parse(text: &str) -> Result<Endpoint, String> {
        let rest = text.strip_prefix("tcp/").ok_or_else(|| {
            format!("{text:?}: an endpoint is tcp/HOST:PORT (only TCP is built in)")
        })?;
        let (host, port) = rest
            .rsplit_once(':')
            .ok_or_else(|| format!("{text:?}: no :PORT"))?;
        let port: u16 = port
            .parse()
            .map_err(|_| format!("{text:?}: port {port:?} is not a number in 0..=65535"))?;
        let bare = host.trim_start_matches('[').trim_end_matches(']');
        if bare.is_empty() || bare.contains(['/', '?', '#', '*']) {
            return Err(format!("{text:?}: {host:?} is not a host name or address"));
        }
        Ok(Endpoint {
            host: host.to_owned(),
            port,
        })
    }

    /// The same host on another port.
    pub fn with_port(&self, port: u16) -> Endpoint {
        Endpoint {
            host: self.host.clone(),
            port,
        }
    }

    /// The port.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Whether every address the host resolves to is a loopback address (`localhost`,
    /// 127.0.0.0/8, ::1): nothing outside this machine can connect.
    pub fn is_loopback(&self) -> bool {
        let bare = self.host.trim_start_matches('[').trim_end_matches(']');
        if let Ok(ip) = bare.parse::<IpAddr>() {
            return ip.is_loopback();
        }
        match (bare, 0).to_socket_addrs() {
            Ok(mut addrs) => addrs.all(|a| a.ip().is_loopback()),
            Err(_) => false,
        }
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "tcp/{}:{}", self.host, self.port)
    }
}

#[cfg(feature = "zenoh")]
/// The key expressions of one run (see the module table).
#[derive(Debug, Clone)]
pub(crate) struct Keys {
    prefix: String,
}

#[cfg(feature = "zenoh")]
impl Keys {
    pub(crate) fn new(run: &str) -> Keys {
        Keys {
            prefix: format!("hawk/{run}"),
        }
    }
    pub(crate) fn tick(&self, i: u32) -> String {
        format!("{}/tick/{i}", self.prefix)
    }
    pub(crate) fn report(&self, i: u32) -> String {
        format!("{}/report/{i}", self.prefix)
    }
    pub(crate) fn reports(&self) -> String {
        format!("{}/report/*", self.prefix)
    }
    pub(crate) fn radio(&self, i: u32) -> String {
        format!("{}/radio/{i}", self.prefix)
    }
    pub(crate) fn radios(&self) -> String {
        format!("{}/radio/*", self.prefix)
    }
    pub(crate) fn end(&self) -> String {
        format!("{}/end", self.prefix)
    }
    pub(crate) fn kill(&self, i: u32) -> String {
        format!("{}/kill/{i}", self.prefix)
    }
    pub(crate) fn world_alive(&self) -> String {
        format!("{}/alive/world", self.prefix)
    }
    /// What agent i's presence tag is made for ([`auth::Sealing::presence_tag`]).
    pub(crate) fn agent_alive_topic(&self, i: u32) -> String {
        format!("{}/alive/agent/{i}", self.prefix)
    }
    pub(crate) fn agent_alive(&self, i: u32, tag: &str) -> String {
        format!("{}/{tag}", self.agent_alive_topic(i))
    }
    /// Every agent presence token, and anything else declared under their prefix: what is
    /// not an agent's own is counted, not believed.
    pub(crate) fn agents_alive(&self) -> String {
        format!("{}/alive/agent/**", self.prefix)
    }
    /// The agent id and tag of a presence token's key (`…/alive/agent/{i}/{tag}`).
    pub(crate) fn presence_of<'a>(&self, key: &'a str) -> Option<(u32, &'a str)> {
        let rest = key
            .strip_prefix(self.prefix.as_str())?
            .strip_prefix("/alive/agent/")?;
        let (id, tag) = rest.split_once('/')?;
        Some((id.parse().ok()?, tag))
    }
}

#[cfg(feature = "zenoh")]
/// The key of agent `i`'s join query.
pub(crate) fn join_key(i: u32) -> String {
    format!("hawk/join/{i}")
}

#[cfg(feature = "zenoh")]
/// The number at the end of a key (`…/report/7` → 7).
pub(crate) fn last_number(key: &str) -> Option<u32> {
    key.rsplit_once('/')?.1.parse().ok()
}

#[cfg(feature = "zenoh")]
fn set(config: &mut ::zenoh::Config, key: &str, value: &str) -> Result<(), TransportError> {
    config
        .insert_json5(key, value)
        .map_err(|e| TransportError::Backend {
            what: format!("zenoh config {key} = {value}"),
            detail: e.to_string(),
        })
}

#[cfg(feature = "zenoh")]
/// What every hawk session has: explicit endpoints only (no multicast or gossip scouting,
/// which would reach other runs' sessions on the network), no admin space, and `link`'s
/// lease and longest wait on a full queue.
fn base_config(mode: &str, link: &Link) -> Result<::zenoh::Config, TransportError> {
    let mut config = ::zenoh::Config::default();
    set(&mut config, "mode", &format!("{mode:?}"))?;
    set(&mut config, "scouting/multicast/enabled", "false")?;
    set(&mut config, "scouting/gossip/enabled", "false")?;
    let ms = |d: Duration| d.as_millis().clamp(1, u32::MAX as u128).to_string();
    set(&mut config, "transport/link/tx/lease", &ms(link.lease))?;
    set(&mut config, "transport/link/tx/keep_alive", "4")?;
    let us = link
        .block
        .as_micros()
        .clamp(1, u32::MAX as u128)
        .to_string();
    set(
        &mut config,
        "transport/link/tx/queue/congestion_control/block/wait_before_close",
        &us,
    )?;
    Ok(config)
}

#[cfg(feature = "zenoh")]
/// The world's session: a router listening on `listen` only.
pub(crate) fn open_router(
    listen: &Endpoint,
    link: &Link,
) -> Result<::zenoh::Session, TransportError> {
    let mut config = base_config("router", link)?;
    set(
        &mut config,
        "listen/endpoints",
        &format!("[{:?}]", listen.to_string()),
    )?;
    set(&mut config, "listen/exit_on_failure", "true")?;
    ::zenoh::open(config).wait().map_err(|e| {
        TransportError::Unreachable(format!(
            "cannot listen on {listen}: {}",
            first_line(&e.to_string())
        ))
    })
}

#[cfg(feature = "zenoh")]
/// An agent's session: a client of the world's router at `world`; fails once `timeout`
/// passed without reaching it (zenoh would otherwise wait forever, DESIGN §5).
pub fn open_client(
    world: &Endpoint,
    timeout: Duration,
    link: &Link,
) -> Result<::zenoh::Session, TransportError> {
    let mut config = base_config("client", link)?;
    set(
        &mut config,
        "connect/endpoints",
        &format!("[{:?}]", world.to_string()),
    )?;
    let ms = timeout.as_millis().clamp(1, i64::MAX as u128);
    set(&mut config, "connect/timeout_ms", &ms.to_string())?;
    set(&mut config, "connect/exit_on_failure", "true")?;
    // An agent started before its world listens tries again soon (zenoh waits 1 s, then
    // longer, by default).
    set(
        &mut config,
        "connect/retry",
        "{ period_init_ms: 20, period_max_ms: 200, period_increase_factor: 1.5 }",
    )?;
    ::zenoh::open(config).wait().map_err(|_| {
        TransportError::Unreachable(format!(
            "cannot reach the world at {world} (nothing answered within {timeout:?})"
        ))
    })
}

#[cfg(feature = "zenoh")]
/// zenoh errors carry the source location on a second line.
fn first_line(text: &str) -> &str {
    let line = text.lines().next().unwrap_or(text);
    line.split(" at /").next().unwrap_or(line)
}

#[cfg(feature = "zenoh")]
pub(crate) fn zerr(what: &str, e: impl fmt::Display) -> TransportError {
    TransportError::Backend {
        what: what.to_owned(),
        detail: first_line(&e.to_string()).to_owned(),
    }
}

#[cfg(feature = "zenoh")]
/// A publisher that blocks when the link's queue is full instead of dropping (zenoh's
/// default for puts): the radio's delivery contract allows no loss.
pub(crate) fn publisher(
    session: &::zenoh::Session,
    key: String,
) -> Result<::zenoh::pubsub::Publisher<'static>, TransportError> {
    session
        .declare_publisher(key.clone())
        .congestion_control(CongestionControl::Block)
        // No hawk session hears itself: an agent subscribes to every radio key, its own
        // included, and its own frames coming back would count as an impostor's.
        .allowed_destination(Locality::Remote)
        .wait()
        .map_err(|e| zerr(&format!("declaring publisher {key}"), e))
}

#[cfg(feature = "zenoh")]
/// A publisher and the key it publishes on (what a frame's tag covers).
pub(crate) struct Outlet {
    publisher: ::zenoh::pubsub::Publisher<'static>,
    key: String,
}

#[cfg(feature = "zenoh")]
impl Outlet {
    pub(crate) fn declare(
        session: &::zenoh::Session,
        key: String,
    ) -> Result<Outlet, TransportError> {
        Ok(Outlet {
            publisher: publisher(session, key.clone())?,
            key,
        })
    }

    /// Publishes `frame`, sealed by `sealing`: `frame` gets its tag appended (the caller's
    /// buffer, reused for the next frame).
    pub(crate) fn put(
        &self,
        sealing: &auth::Sealing,
        frame: &mut Vec<u8>,
    ) -> Result<(), TransportError> {
        sealing.sign(&self.key, frame);
        self.publisher
            .put(frame.as_slice())
            .wait()
            .map_err(|e| zerr("publishing", e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "zenoh")]
    #[test]
    fn a_presence_token_names_its_agent_and_tag_and_nothing_else_does() {
        let k = Keys::new("r1");
        let key = k.agent_alive(3, "ab12");
        assert_eq!(key, "hawk/r1/alive/agent/3/ab12");
        assert_eq!(k.presence_of(&key), Some((3, "ab12")));
        assert_eq!(k.agent_alive_topic(3), "hawk/r1/alive/agent/3");
        for other in [
            "hawk/r1/alive/agent/3",
            "hawk/r1/alive/agent/x/ab12",
            "hawk/r2/alive/agent/3/ab12",
            "hawk/r1/alive/world",
        ] {
            assert_eq!(k.presence_of(other), None, "{other}");
        }
    }

    #[test]
    fn endpoints_parse_and_say_what_is_wrong() {
        let e = Endpoint::parse("tcp/127.0.0.1:7447").unwrap();
        assert_eq!(e.to_string(), "tcp/127.0.0.1:7447");
        assert!(e.is_loopback());
        assert!(Endpoint::parse("tcp/[::1]:1").unwrap().is_loopback());
        assert!(Endpoint::parse("tcp/localhost:1").unwrap().is_loopback());
        assert!(!Endpoint::parse("tcp/0.0.0.0:7447").unwrap().is_loopback());
        assert!(!Endpoint::parse("tcp/192.168.1.2:7447")
            .unwrap()
            .is_loopback());
        for (bad, says) in [
            ("udp/1.2.3.4:1", "tcp/HOST:PORT"),
            ("tcp/1.2.3.4", "no :PORT"),
            ("tcp/1.2.3.4:99999", "not a number"),
            ("tcp/:80", "not a host"),
        ] {
            let err = Endpoint::parse(bad).unwrap_err();
            assert!(err.contains(says), "{bad}: {err}");
        }
    }

    #[cfg(feature = "zenoh")]
    #[test]
    fn keys_end_in_the_agent_id() {
        let k = Keys::new("r1");
        assert_eq!(k.report(7), "hawk/r1/report/7");
        assert_eq!(last_number(&k.report(7)), Some(7));
        assert_eq!(last_number(&k.radio(12)), Some(12));
        assert_eq!(last_number("hawk/r1/report/x"), None);
        assert_eq!(join_key(3), "hawk/join/3");
    }
}
