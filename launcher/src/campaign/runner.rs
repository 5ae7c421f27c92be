//! The worker pool: whole runs on J threads, results back to the caller's thread.
//!
//! Each worker takes the next job from a shared counter and plays it start to finish with
//! [`run_in_process`]; the in-memory bus of a run lives and dies in that worker, so nothing is
//! shared between runs but the pilot flight of a seed with nominal-path threats
//! ([`Pilots`]), flown once for all its methods. The caller sees each result as soon as it is
//! ready (to write it to disk at once) and can stop the pool through `stop`: no new job is
//! started after it is set, the running ones finish.

use super::churn::ChurnRecorder;
use super::plan::{Job, Pilots, Plan};
use super::record::RunRecord;
use anyhow::{anyhow, Context};
use hawk_engine::run_in_process;
use hawk_runtime::error::decision_fault;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

/// How a pool run ended.
#[derive(Debug, Default)]
pub struct PoolOutcome {
    /// Runs that finished and were handed to the callback.
    pub executed: usize,
    /// `stop` was set before every job had started.
    pub stopped: bool,
}

/// Plays one job in this thread, counting its allocation churn on the way; `pilots` places
/// its seed's nominal-path threats.
pub fn run_job(plan: &Plan, pilots: &Pilots, job: Job) -> anyhow::Result<RunRecord> {
    let spec = pilots.spec(plan, job)?;
    let started = Instant::now();
    let mut churn = ChurnRecorder::default();
    let world = run_in_process(&spec, &mut churn)
        .with_context(|| format!("{} seed {}", plan.methods[job.method].name(), job.seed))?;
    let wall = started.elapsed().as_secs_f64();
    Ok(RunRecord::from_world(
        plan.points[job.point].value.clone(),
        spec.method,
        job.seed,
        &world,
        churn.churn(),
        wall,
    ))
}

/// Whether `e` is a run's own decision failing (a user's layer raised, or answered NaN or a
/// wrong shape): that run fails, and the campaign's other runs play on.
fn is_decision_fault(e: &anyhow::Error) -> bool {
    decision_fault(e).is_some()
}

/// Runs `todo` on `workers` threads (at least one) and calls `on_done` for each finished run,
/// on this thread, in completion order. A run whose decision failed is left out and the others
/// play on; the pool then returns the first such failure, with how many there were. Any other
/// failed run, or a failing `on_done`, stops the pool (the running jobs still finish) and is
/// returned.
pub fn execute(
    plan: &Plan,
    todo: &[Job],
    workers: usize,
    stop: &AtomicBool,
    mut on_done: impl FnMut(RunRecord) -> anyhow::Result<()>,
) -> anyhow::Result<PoolOutcome> {
    let next = AtomicUsize::new(0);
    // Errors also raise this private flag, so a failure never sets the caller's `stop`.
    let abort = AtomicBool::new(false);
    let workers = workers.clamp(1, todo.len().max(1));
    let (tx, rx) = mpsc::channel::<anyhow::Result<RunRecord>>();
    let mut outcome = PoolOutcome::default();
    let mut first_error: Option<anyhow::Error> = None;
    let mut faults: Vec<anyhow::Error> = Vec::new();
    let pilots = Pilots::new(plan);
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let tx = tx.clone();
            let (next, abort, pilots) = (&next, &abort, &pilots);
            scope.spawn(move || loop {
                if stop.load(Ordering::SeqCst) || abort.load(Ordering::SeqCst) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(&job) = todo.get(i) else { break };
                let result = run_job(plan, pilots, job);
                let failed = result.as_ref().is_err_and(|e| !is_decision_fault(e));
                if tx.send(result).is_err() || failed {
                    break;
                }
            });
        }
        drop(tx);
        for result in rx {
            let handled = match result {
                Err(e) if is_decision_fault(&e) => {
                    faults.push(e);
                    continue;
                }
                other => other.and_then(|r| on_done(r).map(|()| 1)),
            };
            match handled {
                Ok(n) => outcome.executed += n,
                Err(e) => {
                    abort.store(true, Ordering::SeqCst);
                    first_error.get_or_insert(e);
                }
            }
        }
    });
    if let Some(e) = first_error {
        return Err(e);
    }
    if let Some(first) = faults.first() {
        let more = match faults.len() {
            1 => String::new(),
            n => format!(" ({} more run(s) failed the same way or another)", n - 1),
        };
        return Err(anyhow!("{first:#}{more}"));
    }
    outcome.stopped = outcome.executed < todo.len();
    Ok(outcome)
}
