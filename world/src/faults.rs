//! Fault decisions of the radio: loss (i.i.d. and Gilbert–Elliott) and delay.
//!
//! Every random decision is a pure function of (seed, tick, sender, receiver) and a stream tag:
//! a counter-based hash ([`draw`], SplitMix64 finalisers chained over the key) mapped to a
//! uniform in [0, 1). No generator state is carried, so the decision for one message never
//! depends on how many other messages were judged before it, and a faulty run replays exactly
//! — in-process and multi-process alike, whatever order the links are visited in.
//!
//! The Gilbert–Elliott channel has state (good/bad per directed link), but its transition at
//! tick k is again a pure draw keyed by (seed, k, link), so the state at tick k is a pure
//! function of (seed, k, link). [`FaultModel`] evaluates it lazily: a link is advanced tick by
//! tick only when a message is judged on it, which gives exactly the chain that steps every
//! tick for every link, without touching links that never carry a message.

use hawk_model::scenario::{Faults, GilbertElliott};
use std::collections::HashMap;

/// Stream tags: one per kind of decision, so no two decisions share a draw.
const STREAM_DROP: u64 = 0x01;
const STREAM_GE_INIT: u64 = 0x02;
const STREAM_GE_STEP: u64 = 0x03;
const STREAM_GE_LOSS: u64 = 0x04;
const STREAM_DELAY: u64 = 0x05;

/// The SplitMix64 output function (Steele, Lea & Flood 2014): a bijection of u64 with good
/// avalanche, used here as a hash.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// 64 random bits for decision `stream` of the message on link sender → receiver sent at
/// `tick`, under `seed`. Each key part goes through a full mixing round, so neighbouring ticks
/// or links give unrelated bits.
pub fn draw(seed: u64, stream: u64, tick: u64, sender: u32, receiver: u32) -> u64 {
    let link = (u64::from(sender) << 32) | u64::from(receiver);
    let h = splitmix64(seed ^ splitmix64(stream));
    let h = splitmix64(h ^ tick);
    splitmix64(h ^ link)
}

/// [`draw`] as a uniform in [0, 1) (the top 53 bits).
pub fn uniform(seed: u64, stream: u64, tick: u64, sender: u32, receiver: u32) -> f64 {
    (draw(seed, stream, tick, sender, receiver) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// I.i.d. loss: the message is dropped with probability `p`.
pub fn iid_drop(seed: u64, p: f64, tick: u64, sender: u32, receiver: u32) -> bool {
    p > 0.0 && uniform(seed, STREAM_DROP, tick, sender, receiver) < p
}

/// The delay (ticks) of a delivered message, uniform in `[lo, hi]`.
pub fn delay(seed: u64, lo: u64, hi: u64, tick: u64, sender: u32, receiver: u32) -> u64 {
    if hi <= lo {
        return lo;
    }
    let span = u128::from(hi - lo) + 1;
    let r = u128::from(draw(seed, STREAM_DELAY, tick, sender, receiver));
    // Multiply-high maps the 64 bits onto [0, span) without a modulo's bias hot spot.
    lo + ((r * span) >> 64) as u64
}

/// State of one directed Gilbert–Elliott link: a two-state Markov chain stepped once per
/// tick, each state with its own loss probability ([`GilbertElliott::loss_good`],
/// [`GilbertElliott::loss_bad`]), so that losses come in bursts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeState {
    /// The usual state: few losses; left with probability [`GilbertElliott::p_good_to_bad`]
    /// per tick.
    Good,
    /// A fade: most messages lost; left with probability [`GilbertElliott::p_bad_to_good`]
    /// per tick (mean burst 1/p_BG ticks).
    Bad,
}

/// The state of a link at tick 0: bad with the stationary probability π_B, so a run is
/// stationary from its start.
pub fn ge_initial(ge: &GilbertElliott, seed: u64, sender: u32, receiver: u32) -> GeState {
    if uniform(seed, STREAM_GE_INIT, 0, sender, receiver) < ge.stationary_bad() {
        GeState::Bad
    } else {
        GeState::Good
    }
}

/// One transition of the chain, from the state at tick − 1 to the state at `tick`.
pub fn ge_step(
    ge: &GilbertElliott,
    state: GeState,
    seed: u64,
    tick: u64,
    sender: u32,
    receiver: u32,
) -> GeState {
    let u = uniform(seed, STREAM_GE_STEP, tick, sender, receiver);
    match state {
        GeState::Good if u < ge.p_good_to_bad => GeState::Bad,
        GeState::Bad if u < ge.p_bad_to_good => GeState::Good,
        s => s,
    }
}

/// Whether a message sent at `tick` on a link in `state` is lost.
pub fn ge_loss(
    ge: &GilbertElliott,
    state: GeState,
    seed: u64,
    tick: u64,
    sender: u32,
    receiver: u32,
) -> bool {
    let p = match state {
        GeState::Good => ge.loss_good,
        GeState::Bad => ge.loss_bad,
    };
    p > 0.0 && uniform(seed, STREAM_GE_LOSS, tick, sender, receiver) < p
}

/// What becomes of one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// Lost by the fault model.
    Dropped,
    /// Delivered, possibly late.
    Delivered {
        /// Ticks later than normal: 0 = at the tick after it was sent.
        delay: u64,
    },
}

/// The radio's fault model of one run: the scenario's link faults, the seed, and the lazily
/// evaluated Gilbert–Elliott link states.
#[derive(Debug, Clone)]
pub struct FaultModel {
    seed: u64,
    drop_probability: f64,
    ge: Option<GilbertElliott>,
    delay: (u64, u64),
    /// Per directed link: the state at the tick stored with it.
    links: HashMap<(u32, u32), (GeState, u64)>,
}

impl FaultModel {
    /// The fault model of `faults`' link faults (i.i.d. drop, Gilbert–Elliott, delay), every
    /// decision drawn under `seed` (the run's seed). The agent faults (kill, stall) are not
    /// the radio's and are ignored here.
    pub fn new(faults: &Faults, seed: u64) -> FaultModel {
        FaultModel {
            seed,
            drop_probability: faults.drop_probability,
            ge: faults.gilbert_elliott,
            delay: faults.delay_ticks.bounds(),
            links: HashMap::new(),
        }
    }

    /// No fault at all: every message is delivered on time.
    pub fn is_clean(&self) -> bool {
        self.drop_probability <= 0.0 && self.ge.is_none() && self.delay.1 == 0
    }

    /// The Gilbert–Elliott state of link sender → receiver at `tick` (None without the model).
    /// Ticks must not go backwards on one link; an earlier tick returns the stored state.
    pub fn ge_state(&mut self, tick: u64, sender: u32, receiver: u32) -> Option<GeState> {
        let ge = self.ge?;
        let seed = self.seed;
        let entry = self
            .links
            .entry((sender, receiver))
            .or_insert_with(|| (ge_initial(&ge, seed, sender, receiver), 0));
        while entry.1 < tick {
            entry.1 += 1;
            entry.0 = ge_step(&ge, entry.0, seed, entry.1, sender, receiver);
        }
        Some(entry.0)
    }

    /// The fate of the message on link sender → receiver sent at `tick` (already in range).
    /// I.i.d. loss and the Gilbert–Elliott channel act independently: either may drop it.
    pub fn fate(&mut self, tick: u64, sender: u32, receiver: u32) -> Fate {
        let seed = self.seed;
        let ge_lost = match (self.ge, self.ge_state(tick, sender, receiver)) {
            (Some(ge), Some(state)) => ge_loss(&ge, state, seed, tick, sender, receiver),
            _ => false,
        };
        if ge_lost || iid_drop(seed, self.drop_probability, tick, sender, receiver) {
            return Fate::Dropped;
        }
        let (lo, hi) = self.delay;
        Fate::Delivered {
            delay: delay(seed, lo, hi, tick, sender, receiver),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_pure_and_distinct_across_keys() {
        let a = draw(7, STREAM_DROP, 10, 1, 2);
        assert_eq!(a, draw(7, STREAM_DROP, 10, 1, 2));
        for other in [
            draw(8, STREAM_DROP, 10, 1, 2),
            draw(7, STREAM_DELAY, 10, 1, 2),
            draw(7, STREAM_DROP, 11, 1, 2),
            draw(7, STREAM_DROP, 10, 2, 1),
            draw(7, STREAM_DROP, 10, 1, 3),
        ] {
            assert_ne!(a, other);
        }
    }

    #[test]
    fn uniform_mean_and_range() {
        let n = 100_000u64;
        let mut sum = 0.0;
        for k in 0..n {
            let u = uniform(1, STREAM_DROP, k, 0, 1);
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        let mean = sum / n as f64;
        // σ of the mean = 1/√(12n) ≈ 0.0009.
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
    }

    #[test]
    fn iid_loss_rate_matches_p() {
        let n = 200_000u64;
        let lost = (0..n).filter(|&k| iid_drop(3, 0.2, k, 4, 5)).count() as f64;
        let rate = lost / n as f64;
        // σ = √(p(1−p)/n) ≈ 0.0009.
        assert!((rate - 0.2).abs() < 0.005, "{rate}");
        assert!((0..1000).all(|k| !iid_drop(3, 0.0, k, 4, 5)));
        assert!((0..1000).all(|k| iid_drop(3, 1.0, k, 4, 5)));
    }

    #[test]
    fn delay_is_uniform_over_the_inclusive_range() {
        let mut hist = [0u64; 4];
        let n = 40_000u64;
        for k in 0..n {
            let d = delay(9, 2, 5, k, 0, 1);
            assert!((2..=5).contains(&d));
            hist[(d - 2) as usize] += 1;
        }
        for h in hist {
            let f = h as f64 / n as f64;
            assert!((f - 0.25).abs() < 0.015, "{hist:?}");
        }
        assert_eq!(delay(9, 3, 3, 17, 0, 1), 3);
    }

    fn ge() -> GilbertElliott {
        GilbertElliott {
            p_good_to_bad: 0.02,
            p_bad_to_good: 0.2,
            loss_good: 0.01,
            loss_bad: 0.8,
        }
    }

    #[test]
    fn gilbert_elliott_long_run_loss_is_stationary() {
        let faults = Faults {
            gilbert_elliott: Some(ge()),
            ..Faults::default()
        };
        let mut m = FaultModel::new(&faults, 42);
        let n = 400_000u64;
        let mut lost = 0u64;
        let mut bad = 0u64;
        let mut bursts = 0u64;
        let mut prev = GeState::Good;
        for k in 0..n {
            let s = m.ge_state(k, 0, 1).unwrap();
            bad += u64::from(s == GeState::Bad);
            bursts += u64::from(s == GeState::Bad && prev == GeState::Good);
            prev = s;
            lost += u64::from(m.fate(k, 0, 1) == Fate::Dropped);
        }
        let g = ge();
        let pi_b = g.stationary_bad();
        let frac_bad = bad as f64 / n as f64;
        assert!((frac_bad - pi_b).abs() < 0.01, "{frac_bad} vs {pi_b}");
        let rate = lost as f64 / n as f64;
        let want = g.stationary_loss();
        assert!((rate - want).abs() < 0.01, "{rate} vs {want}");
        // Losses come in bursts: mean bad sojourn 1/p_BG = 5 ticks.
        let sojourn = bad as f64 / bursts as f64;
        assert!((sojourn - 5.0).abs() < 0.5, "{sojourn}");
    }

    #[test]
    fn gilbert_elliott_replays_and_is_lazy_exact() {
        let faults = Faults {
            gilbert_elliott: Some(ge()),
            ..Faults::default()
        };
        // Stepping every tick and jumping straight to tick 5000 give the same state.
        let mut every = FaultModel::new(&faults, 5);
        let mut states = Vec::new();
        for k in 0..=5000 {
            states.push(every.ge_state(k, 2, 3).unwrap());
        }
        let mut lazy = FaultModel::new(&faults, 5);
        assert_eq!(lazy.ge_state(5000, 2, 3).unwrap(), states[5000]);
        assert_eq!(lazy.ge_state(6000, 2, 3), every.ge_state(6000, 2, 3));
        // Interleaving other links changes nothing.
        let mut mixed = FaultModel::new(&faults, 5);
        let fates: Vec<Fate> = (0..3000)
            .map(|k| {
                mixed.fate(k, 9, 8);
                mixed.fate(k, 2, 3)
            })
            .collect();
        let mut alone = FaultModel::new(&faults, 5);
        let again: Vec<Fate> = (0..3000).map(|k| alone.fate(k, 2, 3)).collect();
        assert_eq!(fates, again);
        // Another seed is another realisation.
        let mut other = FaultModel::new(&faults, 6);
        let differ: Vec<Fate> = (0..3000).map(|k| other.fate(k, 2, 3)).collect();
        assert_ne!(fates, differ);
    }

    #[test]
    fn clean_model_delivers_everything_on_time() {
        let mut m = FaultModel::new(&Faults::default(), 1);
        assert!(m.is_clean());
        assert!((0..1000).all(|k| m.fate(k, 0, 1) == Fate::Delivered { delay: 0 }));
    }
}
