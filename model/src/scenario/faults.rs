//! `[faults]`: what goes wrong in a run — lossy and late radio links, killed and stalled agents.
//!
//! The table is data only: the world's medium turns the link faults into per-message decisions
//! (pure functions of seed, tick, sender and receiver, `hawk_world::faults`), the engine or the
//! launcher executes the agent faults. A sparse comm graph needs no fault: set `params.D_com`.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Largest accepted message delay (ticks). Every transport keeps each sender's last
/// `max_delay + 2` messages, so the bound is also a memory bound (10 s at dt = 0.01 s).
pub const MAX_DELAY_TICKS: u64 = 1000;

/// `[faults]`. Every field defaults to "no fault", so an absent table is a clean run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Faults {
    /// Independent loss of each message on each link with this probability, in [0, 1].
    pub drop_probability: f64,
    /// Bursty loss: a Gilbert–Elliott two-state channel per directed link
    /// (`[faults.gilbert_elliott]`). A message is lost when either model drops it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gilbert_elliott: Option<GilbertElliott>,
    /// Extra delay (ticks) of each delivered message: `d` or `[min, max]` (uniform, inclusive).
    /// A message sent at tick k then reaches its receiver at tick k + 1 + d.
    pub delay_ticks: DelayTicks,
    /// Agents that die (`[[faults.kill]]`): they stop answering for good at `at_s`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub kill: Vec<Kill>,
    /// Agents that stall (`[[faults.stall]]`): no ticks, no messages in
    /// `[from_s, from_s + duration_s)`, then they resume with their own memory.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stall: Vec<Stall>,
}

/// `[faults.gilbert_elliott]`: per tick, a link in state good moves to bad with
/// `p_good_to_bad`, a bad link back with `p_bad_to_good`; a message is lost with `loss_good` /
/// `loss_bad` in the state its link is in at its send tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GilbertElliott {
    /// Probability per tick that a good link turns bad, in [0, 1].
    pub p_good_to_bad: f64,
    /// Probability per tick that a bad link turns good again, in [0, 1].
    pub p_bad_to_good: f64,
    /// Loss probability of a message sent while its link is good, in [0, 1].
    pub loss_good: f64,
    /// Loss probability of a message sent while its link is bad, in [0, 1].
    pub loss_bad: f64,
}

impl Default for GilbertElliott {
    /// Mean bursts of 10 ticks, 10 % of the time bad, everything lost while bad.
    fn default() -> Self {
        GilbertElliott {
            p_good_to_bad: 0.0111,
            p_bad_to_good: 0.1,
            loss_good: 0.0,
            loss_bad: 1.0,
        }
    }
}

impl GilbertElliott {
    /// Stationary probability of the bad state, π_B = p_GB / (p_GB + p_BG); 0 for a chain
    /// that never leaves good.
    pub fn stationary_bad(&self) -> f64 {
        let s = self.p_good_to_bad + self.p_bad_to_good;
        if s > 0.0 {
            self.p_good_to_bad / s
        } else {
            0.0
        }
    }

    /// Long-run loss rate (1 − π_B)·loss_good + π_B·loss_bad.
    pub fn stationary_loss(&self) -> f64 {
        let b = self.stationary_bad();
        (1.0 - b) * self.loss_good + b * self.loss_bad
    }
}

/// `delay_ticks = d` or `delay_ticks = [min, max]`.
///
/// Deserialised by hand rather than as an untagged enum: serde's untagged error ("data did not
/// match any variant") would not say that a delay cannot be negative or must be whole.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum DelayTicks {
    /// Every delivered message is delayed by this many ticks.
    Fixed(u64),
    /// Each delivered message is delayed by a number of ticks drawn uniformly from
    /// `[min, max]` (inclusive).
    Uniform([u64; 2]),
}

impl Default for DelayTicks {
    fn default() -> Self {
        DelayTicks::Fixed(0)
    }
}

struct DelayVisitor;

const DELAY_EXPECTED: &str = "a whole number of ticks ≥ 0, or [min, max] of them";

fn non_negative_ticks<E: de::Error>(v: i64) -> Result<u64, E> {
    u64::try_from(v).map_err(|_| {
        E::custom(format!(
            "a delay cannot be negative (got {v} ticks): expected {DELAY_EXPECTED}"
        ))
    })
}

impl<'de> Visitor<'de> for DelayVisitor {
    type Value = DelayTicks;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(DELAY_EXPECTED)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<DelayTicks, E> {
        Ok(DelayTicks::Fixed(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<DelayTicks, E> {
        non_negative_ticks(v).map(DelayTicks::Fixed)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<DelayTicks, A::Error> {
        let mut next = || -> Result<Option<u64>, A::Error> {
            match seq.next_element::<i64>()? {
                Some(v) => non_negative_ticks(v).map(Some),
                None => Ok(None),
            }
        };
        let (Some(a), Some(b), None) = (next()?, next()?, next()?) else {
            return Err(de::Error::custom(format!(
                "a delay range has exactly two entries: expected {DELAY_EXPECTED}"
            )));
        };
        Ok(DelayTicks::Uniform([a, b]))
    }
}

impl<'de> Deserialize<'de> for DelayTicks {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(DelayVisitor)
    }
}

impl DelayTicks {
    /// `(min, max)` of the delay in ticks.
    pub fn bounds(&self) -> (u64, u64) {
        match *self {
            DelayTicks::Fixed(d) => (d, d),
            DelayTicks::Uniform([a, b]) => (a, b),
        }
    }
}

/// `[[faults.kill]]`: agent `agent` stops answering for good at sim time `at_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kill {
    /// The agent (UAV id) that dies.
    pub agent: u32,
    /// Sim time (s) from which it no longer answers.
    pub at_s: f64,
}

/// `[[faults.stall]]`: agent `agent` is silent in `[from_s, from_s + duration_s)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stall {
    /// The agent (UAV id) that stalls.
    pub agent: u32,
    /// Sim time (s) at which the stall begins.
    pub from_s: f64,
    /// Length of the stall (s).
    pub duration_s: f64,
}

/// Tolerance (s) when comparing a tick's time k·dt with a fault time, so that `at_s = 10` hits
/// tick 1000 at dt = 0.01 although 1000·0.01 ≠ 10 in floating point.
const TIME_EPS: f64 = 1e-9;

impl Faults {
    /// Whether any radio fault (loss or delay) is configured.
    pub fn has_link_faults(&self) -> bool {
        self.drop_probability > 0.0 || self.gilbert_elliott.is_some() || self.max_delay() > 0
    }

    /// Largest delay (ticks) a message can get.
    pub fn max_delay(&self) -> u64 {
        self.delay_ticks.bounds().1
    }

    /// Agent `agent` has been killed by sim time `t`.
    pub fn killed(&self, agent: u32, t: f64) -> bool {
        self.kill
            .iter()
            .any(|k| k.agent == agent && t + TIME_EPS >= k.at_s)
    }

    /// Agent `agent` is stalled at sim time `t`.
    pub fn stalled(&self, agent: u32, t: f64) -> bool {
        self.stall.iter().any(|s| {
            s.agent == agent && t + TIME_EPS >= s.from_s && t + TIME_EPS < s.from_s + s.duration_s
        })
    }

    /// Agent `agent` does not run at sim time `t` (killed or stalled).
    pub fn silent(&self, agent: u32, t: f64) -> bool {
        self.killed(agent, t) || self.stalled(agent, t)
    }
}
