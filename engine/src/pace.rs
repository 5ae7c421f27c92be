//! `--realtime`: the world's tick clock. Tick k is due at `start + k · dt / speed`; the world
//! sleeps (never spins) until then, and the agents' reports of tick k are due when tick k + 1
//! is. A world that is itself late starts the tick at once and counts it.

use std::time::{Duration, Instant};

/// The `--realtime` tick clock (see the module docs).
#[derive(Debug, Clone)]
pub struct Pacer {
    /// Due time of tick 0: the first [`Pacer::wait_for`] (startup is not play).
    start: Option<Instant>,
    period: Duration,
    /// Ticks started after their due time.
    pub late_ticks: u64,
}

impl Pacer {
    /// A clock of ticks `dt / speed` apart, starting at the first wait. `None` when the
    /// period is not a positive finite duration.
    pub fn new(dt: f64, speed: f64) -> Option<Pacer> {
        let period = Duration::try_from_secs_f64(dt / speed).ok()?;
        (!period.is_zero()).then_some(Pacer {
            start: None,
            period,
            late_ticks: 0,
        })
    }

    /// The clock of a run played at `speed` × real time, or none (`speed` is `None`: as fast
    /// as it goes); an error naming `flag` when that speed gives no usable tick period.
    pub fn for_speed(dt: f64, speed: Option<f64>, flag: &str) -> anyhow::Result<Option<Pacer>> {
        speed
            .map(|x| {
                Pacer::new(dt, x)
                    .ok_or_else(|| anyhow::anyhow!("{flag} {x}: no usable tick period"))
            })
            .transpose()
    }

    /// Wall time between ticks: dt / speed.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// When tick `k` is due.
    pub fn due(&self, k: u64) -> Instant {
        let k = u32::try_from(k).unwrap_or(u32::MAX);
        self.start.unwrap_or_else(Instant::now) + self.period.saturating_mul(k)
    }

    /// Sleep until tick `k` is due (the first call starts the clock, as tick `k`). Waiting
    /// for the tick after the last one makes the run last its simulated duration.
    pub fn wait_for(&mut self, k: u64) {
        if self.start.is_none() {
            let k = u32::try_from(k).unwrap_or(u32::MAX);
            let now = Instant::now();
            self.start = Some(
                now.checked_sub(self.period.saturating_mul(k))
                    .unwrap_or(now),
            );
        }
        let due = self.due(k);
        let now = Instant::now();
        if now < due {
            std::thread::sleep(due - now);
        } else if now > due + self.period / 10 {
            // Beyond a tenth of a period the tick is late, not merely jittered.
            self.late_ticks += 1;
        }
    }

    /// How long the reports of tick `k` may still take: until tick k + 1 is due.
    pub fn deadline_of(&self, k: u64) -> Duration {
        self.due(k.saturating_add(1))
            .saturating_duration_since(Instant::now())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_due_one_period_apart_and_waiting_sleeps_until_then() {
        let mut p = Pacer::new(0.01, 2.0).unwrap();
        assert_eq!(p.period(), Duration::from_millis(5));
        let before = Instant::now();
        p.wait_for(0);
        assert_eq!(p.due(4) - p.due(0), Duration::from_millis(20));
        p.wait_for(3);
        assert!(Instant::now() >= p.due(3));
        assert!(before.elapsed() >= Duration::from_millis(15));
        assert!(p.deadline_of(3) <= Duration::from_millis(5));
    }

    #[test]
    fn a_bad_speed_has_no_clock() {
        assert!(Pacer::new(0.01, 0.0).is_none());
        assert!(Pacer::new(0.01, f64::NAN).is_none());
        assert!(Pacer::new(0.01, -1.0).is_none());
    }
}
