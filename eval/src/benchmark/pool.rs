//! A worker pool for episodes: each worker thread builds its own state (an `Env` is not `Send`, and every
//! worker needs its own MuJoCo data and policy copy), takes jobs from a shared queue in order, and sends each
//! result back to the calling thread, which consumes them as they come (writing JSONL, a progress bar).

use std::sync::{mpsc, Mutex};

use crate::error::EvalError;

/// Runs `jobs` on `workers` threads. `make` builds one worker's state (on its thread); `work` runs one job;
/// `sink` sees every result on the calling thread in completion order. A worker whose `make` fails reports
/// the error once, as [`EvalError::Worker`] with its index, and stops; the other workers go on, and the first
/// such error is returned at the end, after every result that could be produced has reached `sink`. An error
/// from `sink` stops the pool (workers finish their current job) and is returned.
///
/// Where the command [`install`](crate::interrupt::install)ed the signal handlers, a SIGINT or SIGTERM stops
/// the pool between two results: the result being passed to `sink` completes, then the process ends through
/// [`interrupt::stop_now`](crate::interrupt::stop_now) (jobs in progress are abandoned; they rerun on resume).
pub fn run_pool<J, R, W>(
    jobs: Vec<J>,
    workers: usize,
    make: impl Fn() -> Result<W, EvalError> + Sync,
    work: impl Fn(&mut W, J) -> R + Sync,
    mut sink: impl FnMut(R) -> Result<(), EvalError>,
) -> Result<(), EvalError>
where
    J: Send,
    R: Send,
{
    let queue = Mutex::new(jobs.into_iter());
    let stop = std::sync::atomic::AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Result<R, EvalError>>();
    std::thread::scope(|s| {
        for index in 0..workers.max(1) {
            let tx = tx.clone();
            let (queue, stop, make, work) = (&queue, &stop, &make, &work);
            s.spawn(move || {
                let mut state = match make() {
                    Ok(w) => w,
                    Err(e) => {
                        let _ = tx.send(Err(EvalError::Worker {
                            index,
                            source: Box::new(e),
                        }));
                        return;
                    }
                };
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    let next = queue.lock().ok().and_then(|mut q| q.next());
                    let Some(job) = next else { break };
                    if tx.send(Ok(work(&mut state, job))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut first_err = None;
        loop {
            if let Some(signal) = crate::interrupt::pending() {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
                crate::interrupt::stop_now(signal);
            }
            let r = match rx.recv_timeout(std::time::Duration::from_millis(100)) {
                Ok(r) => r,
                Err(mpsc::RecvTimeoutError::Timeout) => continue,
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            match r {
                Ok(r) => {
                    if let Err(e) = sink(r) {
                        stop.store(true, std::sync::atomic::Ordering::Relaxed);
                        first_err.get_or_insert(e);
                    }
                }
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        first_err.map_or(Ok(()), Err)
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn every_job_runs_once_whatever_the_worker_count() {
        for workers in [1, 2, 5] {
            let mut got = Vec::new();
            run_pool(
                (0..50).collect(),
                workers,
                || Ok(()),
                |_, j: u32| j * 2,
                |r| {
                    got.push(r);
                    Ok(())
                },
            )
            .unwrap();
            got.sort_unstable();
            assert_eq!(got, (0..50).map(|j| j * 2).collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_failing_worker_does_not_lose_the_others_results() {
        let n = std::sync::atomic::AtomicUsize::new(0);
        let mut got = 0;
        let r = run_pool(
            (0..20).collect(),
            3,
            || {
                if n.fetch_add(1, std::sync::atomic::Ordering::SeqCst) == 0 {
                    Err(EvalError::Io {
                        path: "policy.safetensors".into(),
                        source: std::io::ErrorKind::NotFound.into(),
                    })
                } else {
                    Ok(())
                }
            },
            |_, j: u32| j,
            |_| {
                got += 1;
                Ok(())
            },
        );
        match r {
            Err(EvalError::Worker { index, source }) => {
                assert!(index < 3, "{index}");
                assert!(matches!(*source, EvalError::Io { .. }), "{source}");
            }
            other => panic!("expected the failed worker's error, got {other:?}"),
        }
        assert_eq!(got, 20);
    }
}
