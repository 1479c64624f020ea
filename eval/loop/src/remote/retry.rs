//! Which policy-server faults are worth another attempt, and the bounded retry loop with exponential backoff.
//!
//! A fault is *transient* when the same request may succeed a moment later: the server is not (yet) listening
//! or restarting (connection refused or reset), it is overloaded or stuck (timeout, HTTP 503, 429), or it
//! crashed while answering (HTTP 500, a reply cut short). It is *permanent* when the server did answer and
//! the answer itself is wrong — the string `"error"` (deploy.py's answer to an exception in the model), a
//! malformed or wrongly shaped reply, NaN actions, HTTP 4xx (401 included: the secret is missing or wrong),
//! HTTP 3xx (a redirect, which the client never follows): repeating the identical request to a
//! deterministic model would give the identical wrong answer, so it is reported at once.

use super::config::RemoteVlaConfig;
use crate::error::LoopError;
use std::time::Duration;

/// The outcome of one failed attempt.
#[derive(Debug)]
pub(crate) enum Fault {
    /// Worth retrying; the text says what happened.
    Transient(String),
    /// Reported as is.
    Permanent(LoopError),
}

/// Whether an HTTP status is a transient fault: 5xx, 408 Request Timeout, 429 Too Many Requests.
pub(crate) fn transient_status(code: u16) -> bool {
    code >= 500 || code == 408 || code == 429
}

/// Whether a ureq error (no status: those are [`transient_status`]) is a transient fault.
pub(crate) fn transient_ureq(e: &ureq::Error) -> bool {
    use ureq::Error as E;
    matches!(
        e,
        // Refused, reset, broken pipe, EOF before the reply: the server is down, restarting or crashed.
        E::Io(_) | E::ConnectionFailed | E::Timeout(_) | E::BodyStalled
            // A reply cut off or garbled at the HTTP level (a worker killed mid-write).
            | E::Protocol(_)
    )
}

/// How a call that ran out of attempts or hit a permanent fault ended.
#[derive(Debug)]
pub(crate) struct GaveUp {
    /// The error to report.
    pub(crate) error: LoopError,
    /// Attempts made, the last included.
    pub(crate) attempts: u32,
}

/// Runs `attempt(i)` for `i = 0, 1, …` until it succeeds, fails permanently or `max_retries + 1` attempts
/// have failed transiently, calling `sleep(config.backoff(i))` before attempt `i > 0`. Returns the value and
/// the number of attempts made. After the last transient fault, the error is [`LoopError::Unavailable`]
/// naming the last fault, the attempts and the other faults seen.
pub(crate) fn with_retries<T>(
    config: &RemoteVlaConfig,
    mut sleep: impl FnMut(Duration),
    mut attempt: impl FnMut(u32) -> Result<T, Fault>,
) -> Result<(T, u32), GaveUp> {
    let mut faults: Vec<String> = Vec::new();
    for i in 0..=config.max_retries {
        if i > 0 {
            sleep(config.backoff(i));
        }
        match attempt(i) {
            Ok(v) => return Ok((v, i + 1)),
            Err(Fault::Permanent(error)) => {
                return Err(GaveUp {
                    error,
                    attempts: i + 1,
                })
            }
            Err(Fault::Transient(m)) => faults.push(m),
        }
    }
    let attempts = config.max_retries + 1;
    let last = faults.pop().unwrap_or_default();
    // Distinct earlier faults say whether the server changed behaviour (refused, then 500s, ...).
    let mut earlier: Vec<String> = Vec::new();
    for f in faults {
        if f != last && !earlier.contains(&f) {
            earlier.push(f);
        }
    }
    Err(GaveUp {
        error: LoopError::Unavailable {
            url: config.url.clone(),
            attempts,
            last,
            earlier,
        },
        attempts,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn config(max_retries: u32) -> RemoteVlaConfig {
        RemoteVlaConfig {
            max_retries,
            backoff_initial_s: 0.1,
            backoff_factor: 2.0,
            backoff_max_s: 0.3,
            ..Default::default()
        }
    }

    #[test]
    fn statuses() {
        for c in [500, 502, 503, 504, 408, 429] {
            assert!(transient_status(c), "{c}");
        }
        for c in [400, 404, 405, 413, 422] {
            assert!(!transient_status(c), "{c}");
        }
        assert!(transient_ureq(&ureq::Error::ConnectionFailed));
        assert!(transient_ureq(&ureq::Error::Timeout(ureq::Timeout::Global)));
        assert!(!transient_ureq(&ureq::Error::BodyExceedsLimit(10)));
        assert!(!transient_ureq(&ureq::Error::HostNotFound));
    }

    #[test]
    fn exhausted_retries_are_unavailable_with_the_faults_seen() {
        let mut waits = Vec::new();
        let r: Result<((), u32), GaveUp> = with_retries(
            &config(3),
            |d| waits.push(d.as_secs_f64()),
            |i| {
                Err(Fault::Transient(match i {
                    0 => "refused".into(),
                    1 => "timeout".into(),
                    _ => "HTTP 500".into(),
                }))
            },
        );
        let g = r.unwrap_err();
        assert_eq!(g.attempts, 4);
        assert_eq!(waits, vec![0.1, 0.2, 0.3]);
        let text = g.error.to_string();
        match g.error {
            LoopError::Unavailable {
                attempts,
                last,
                earlier,
                ..
            } => {
                assert_eq!(attempts, 4);
                assert_eq!(last, "HTTP 500");
                // The repeated 500 is the last fault, not an earlier one.
                assert_eq!(earlier, ["refused", "timeout"]);
            }
            other => panic!("{other:?}"),
        }
        assert!(
            text.contains(
                "unavailable: HTTP 500 (gave up after 4 attempts; earlier: refused | timeout)"
            ),
            "{text}"
        );
    }

    proptest! {
        /// The loop makes exactly min(first success or permanent fault + 1, max_retries + 1) attempts,
        /// sleeps once before each attempt but the first, and returns the right outcome.
        #[test]
        fn attempts_are_bounded_and_counted(
            max_retries in 0u32..8,
            outcomes in proptest::collection::vec(0u8..3, 1..12),
        ) {
            let c = config(max_retries);
            let (mut calls, mut sleeps) = (0u32, 0u32);
            // 0 = transient, 1 = permanent, 2 = success; past the script's end: transient.
            let r = with_retries(&c, |_| sleeps += 1, |i| {
                calls += 1;
                match outcomes.get(i as usize).copied().unwrap_or(0) {
                    0 => Err(Fault::Transient(format!("t{i}"))),
                    1 => Err(Fault::Permanent(LoopError::ServerError { url: c.url.clone() })),
                    _ => Ok(i),
                }
            });
            let stop = outcomes.iter().position(|o| *o != 0).map(|p| p as u32);
            let expected_calls = stop.map_or(max_retries + 1, |p| (p + 1).min(max_retries + 1));
            prop_assert_eq!(calls, expected_calls);
            prop_assert_eq!(sleeps, calls - 1);
            match (stop.filter(|p| *p <= max_retries).map(|p| outcomes[p as usize]), r) {
                (Some(2), Ok((v, n))) => { prop_assert_eq!(v + 1, n); prop_assert_eq!(n, calls); }
                (Some(1), Err(g)) => {
                    let ok = matches!(g.error, LoopError::ServerError { .. });
                    prop_assert!(ok);
                    prop_assert_eq!(g.attempts, calls);
                }
                (None, Err(g)) => {
                    let ok = matches!(g.error, LoopError::Unavailable { attempts, .. } if attempts == max_retries + 1);
                    prop_assert!(ok);
                    prop_assert_eq!(g.attempts, max_retries + 1);
                }
                (s, r) => prop_assert!(false, "stop {:?} gave {:?}", s, r.map(|x| x.1).map_err(|g| g.error)),
            }
        }
    }
}
