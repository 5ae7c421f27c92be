//! The progress bar: runs done, ETA and the running success rate of each method.
//!
//! Drawn on stderr, and only when stderr is a terminal (indicatif hides itself otherwise),
//! so logs and pipes get the table alone.

use super::record::RunRecord;
use hawk_model::SafetyMethod;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::Duration;

/// The campaign's progress bar on stderr, with each method's successes so far.
pub struct Progress {
    bar: ProgressBar,
    methods: Vec<SafetyMethod>,
    /// (successes, runs) per method, including resumed runs.
    tally: Vec<(u64, u64)>,
}

impl Progress {
    /// A bar over `total` runs of which `done` (resumed) are already finished.
    pub fn new(total: u64, methods: &[SafetyMethod], visible: bool) -> Progress {
        let target = if visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(total), target);
        let style = ProgressStyle::with_template(
            "{bar:30.cyan/blue} {pos}/{len} runs · {elapsed_precise} · ETA {eta} · {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("█▉▊▋▌▍▎▏ ");
        bar.set_style(style);
        bar.enable_steady_tick(Duration::from_millis(250));
        Progress {
            bar,
            methods: methods.to_vec(),
            tally: vec![(0, 0); methods.len()],
        }
    }

    /// Counts a finished (or resumed) run; `fresh` runs also advance the ETA clock.
    pub fn record(&mut self, r: &RunRecord, fresh: bool) {
        if let Some(i) = self.methods.iter().position(|&m| m == r.method) {
            self.tally[i].0 += u64::from(r.success);
            self.tally[i].1 += 1;
        }
        if fresh {
            self.bar.inc(1);
        } else {
            // Resumed runs are done but took no time now: keep them out of the rate.
            self.bar.set_position(self.bar.position() + 1);
            self.bar.reset_eta();
        }
        let msg: Vec<String> = self
            .methods
            .iter()
            .zip(&self.tally)
            .filter(|(_, t)| t.1 > 0)
            .map(|(m, (s, n))| format!("{m} {:.2}", *s as f64 / *n as f64))
            .collect();
        self.bar.set_message(msg.join(" · "));
    }

    /// Prints a line above the bar (or plainly when the bar is hidden).
    pub fn note(&self, line: &str) {
        if self.bar.is_hidden() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
