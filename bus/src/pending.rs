//! The agents a world still waits for in one gather (a tick's reports, the final accounts):
//! the bookkeeping the iceoryx2 and the zenoh world share. How they sleep between looks, and
//! how they learn that an agent died, is each transport's own.

/// The agents not yet heard from, ascending by id at the start (removal may reorder them).
#[derive(Debug, Default)]
pub(crate) struct Pending(Vec<u32>);

impl Pending {
    /// Room for `n_agents`, so that a gather allocates nothing.
    pub(crate) fn with_capacity(n_agents: usize) -> Pending {
        Pending(Vec::with_capacity(n_agents))
    }

    /// Waits for `expected` now: ids out of the run (`n_agents`) dropped, each id once.
    pub(crate) fn expect(&mut self, expected: &[u32], n_agents: usize) {
        self.0.clear();
        self.0.extend(
            expected
                .iter()
                .copied()
                .filter(|&i| (i as usize) < n_agents),
        );
        self.0.sort_unstable();
        self.0.dedup();
    }

    /// Offers every pending agent to `drain`; each that gives an item is pushed to `got` and
    /// no longer pending. Returns how many did; stops at the first error.
    pub(crate) fn drain_into<T, E>(
        &mut self,
        got: &mut Vec<T>,
        mut drain: impl FnMut(usize) -> Result<Option<T>, E>,
    ) -> Result<usize, E> {
        let (mut at, before) = (0, self.0.len());
        while at < self.0.len() {
            match drain(self.0[at] as usize)? {
                Some(x) => {
                    got.push(x);
                    self.0.swap_remove(at);
                }
                None => at += 1,
            }
        }
        Ok(before - self.0.len())
    }

    /// Stops waiting for the agents `gone` says are gone; returns how many.
    pub(crate) fn drop_gone(&mut self, mut gone: impl FnMut(u32) -> bool) -> usize {
        let before = self.0.len();
        self.0.retain(|&i| !gone(i));
        before - self.0.len()
    }

    /// How many are still pending.
    pub(crate) fn len(&self) -> usize {
        self.0.len()
    }

    /// No one is pending.
    pub(crate) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expects_each_agent_of_the_run_once_and_takes_what_they_give() {
        let mut p = Pending::with_capacity(4);
        p.expect(&[3, 1, 3, 9, 0], 4);
        assert_eq!(p.len(), 3, "9 is not in the run; 3 once");
        let mut got = Vec::new();
        let taken = p
            .drain_into(&mut got, |i| Ok::<_, ()>((i != 1).then_some(i * 10)))
            .unwrap();
        assert_eq!(taken, 2);
        got.sort_unstable();
        assert_eq!(got, [0, 30]);
        assert_eq!(p.drop_gone(|i| i == 1), 1);
        assert!(p.is_empty());
        // An error stops the look and leaves the rest pending.
        p.expect(&[0, 1], 4);
        assert_eq!(
            p.drain_into(&mut got, |_| Err::<Option<usize>, _>("bad")),
            Err("bad")
        );
        assert_eq!(p.len(), 2);
    }
}
