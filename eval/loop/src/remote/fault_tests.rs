//! The client against the faulty stand-in server: every fault of issue 9, each retried or not as it should be,
//! with the attempts counted on both sides. Timeouts are 150–400 ms and waits 10–40 ms, so the suite stays fast.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::faulty_server::{valid_chunk, FaultyServer, Reply};
use super::json_numpy::encode_f64;
use super::tests::{images, obs, PROPRIO};
use super::*;
use std::net::TcpListener;
use std::time::{Duration, Instant};

const MS: Duration = Duration::from_millis(1);

fn config(url: &str, max_retries: u32, timeout_s: f64) -> RemoteVlaConfig {
    RemoteVlaConfig {
        url: url.into(),
        timeout_s,
        connect_timeout_s: timeout_s,
        max_retries,
        backoff_initial_s: 0.01,
        backoff_factor: 2.0,
        backoff_max_s: 0.04,
        ..Default::default()
    }
}

/// One `act` call with the test observation.
fn act(vla: &mut RemoteVla) -> Result<PolicyOutput, LoopError> {
    let imgs = images();
    vla.act(&obs(&PROPRIO, &imgs, "put the bowl on the plate"))
}

/// The message of a permanent transport fault (HTTP 4xx, an oversized reply).
fn transport_message(r: Result<PolicyOutput, LoopError>) -> String {
    match r {
        Err(LoopError::Transport { message, .. }) => message,
        other => panic!("expected a transport error, got {other:?}"),
    }
}

/// Retries run out: the attempts, the last fault, and the full message (what an errored record keeps).
fn unavailable(r: Result<PolicyOutput, LoopError>) -> (u32, String, String) {
    let e = r.expect_err("retries should run out");
    let text = e.to_string();
    match e {
        LoopError::Unavailable { attempts, last, .. } => (attempts, last, text),
        other => panic!("expected Unavailable, got {other:?}"),
    }
}

#[test]
fn http_500_then_ok_is_retried_until_it_succeeds() {
    let server = FaultyServer::start(vec![Reply::Status(500), Reply::Status(503), Reply::Ok]);
    let mut vla = RemoteVla::new(config(&server.url, 3, 0.3)).unwrap();
    let out = act(&mut vla).unwrap();
    // The third request (index 2) got through.
    assert_eq!(out.actions[0][0], 2.0);
    assert_eq!(server.requests(), 3);
    let s = vla.stats();
    assert_eq!((s.calls, s.attempts, s.failed_calls), (1, 3, 0));
}

#[test]
fn http_500_forever_fails_after_max_retries_plus_one_attempts() {
    let server = FaultyServer::start(vec![Reply::Status(500)]);
    let mut vla = RemoteVla::new(config(&server.url, 2, 0.3)).unwrap();
    let t0 = Instant::now();
    let (attempts, last, message) = unavailable(act(&mut vla));
    assert_eq!(attempts, 3);
    assert!(last.contains("HTTP 500"), "{last}");
    assert!(last.contains("stand-in failure"), "{last}");
    assert!(
        message.contains(&server.url) && message.contains("unavailable: HTTP 500"),
        "{message}"
    );
    assert!(message.contains("gave up after 3 attempts"), "{message}");
    assert_eq!(server.requests(), 3);
    // Both waits (10 ms, 20 ms) were taken.
    assert!(t0.elapsed() >= 30 * MS);
    let s = vla.stats();
    assert_eq!((s.calls, s.attempts, s.failed_calls), (1, 3, 1));
    // The next call starts afresh with its own attempts.
    assert_eq!(unavailable(act(&mut vla)).0, 3);
    assert_eq!(server.requests(), 6);
}

#[test]
fn a_stuck_server_is_a_timeout_retried_then_reported() {
    let server = FaultyServer::start(vec![Reply::Hang]);
    let mut vla = RemoteVla::new(config(&server.url, 1, 0.15)).unwrap();
    let t0 = Instant::now();
    let (attempts, last, message) = unavailable(act(&mut vla));
    assert_eq!(attempts, 2);
    assert!(last.contains("timeout"), "{last}");
    assert!(message.contains("gave up after 2 attempts"), "{message}");
    assert_eq!(server.requests(), 2);
    // Two 150 ms attempts and a 10 ms wait; far below the 5 s the stand-in would hang.
    let dt = t0.elapsed();
    assert!(dt >= 300 * MS && dt < 2000 * MS, "{dt:?}");
}

#[test]
fn slower_than_the_timeout_is_a_timeout_and_the_retry_gets_through() {
    let server = FaultyServer::start(vec![Reply::Delay(600 * MS, Box::new(Reply::Ok)), Reply::Ok]);
    let mut vla = RemoteVla::new(config(&server.url, 2, 0.2)).unwrap();
    let out = act(&mut vla).unwrap();
    assert_eq!(out.actions[0][0], 1.0);
    assert_eq!(server.requests(), 2);
    // With no retries the same slow reply is an error naming the timeout.
    let server = FaultyServer::start(vec![Reply::Delay(600 * MS, Box::new(Reply::Ok))]);
    let mut vla = RemoteVla::new(config(&server.url, 0, 0.2)).unwrap();
    let (attempts, last, _) = unavailable(act(&mut vla));
    assert_eq!(attempts, 1);
    assert!(last.contains("timeout"), "{last}");
}

#[test]
fn slow_but_within_the_timeout_is_fine() {
    let server = FaultyServer::start(vec![Reply::Delay(100 * MS, Box::new(Reply::Ok))]);
    let mut vla = RemoteVla::new(config(&server.url, 3, 0.4)).unwrap();
    let t0 = Instant::now();
    assert_eq!(act(&mut vla).unwrap().actions.len(), 8);
    assert!(t0.elapsed() >= 100 * MS);
    assert_eq!(server.requests(), 1);
    assert_eq!(vla.stats().attempts, 1);
}

/// A loopback port with nothing listening (bound, then released).
fn free_port() -> std::net::SocketAddr {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap()
}

#[test]
fn connection_refused_is_retried_then_reported() {
    let addr = free_port();
    let mut vla = RemoteVla::new(config(&format!("http://{addr}/act"), 2, 0.3)).unwrap();
    let t0 = Instant::now();
    let (attempts, last, message) = unavailable(act(&mut vla));
    assert_eq!(attempts, 3);
    assert!(last.to_lowercase().contains("refused"), "{last}");
    assert!(message.contains("gave up after 3 attempts"), "{message}");
    assert!(t0.elapsed() >= 30 * MS);
    assert_eq!(vla.stats().attempts, 3);
}

#[test]
fn a_server_that_comes_up_late_is_reached_by_a_retry() {
    // As a policy server still loading its weights: refused at first, then serving on the same port.
    let addr = free_port();
    let late = std::thread::spawn(move || {
        std::thread::sleep(60 * MS);
        FaultyServer::start_on(TcpListener::bind(addr).unwrap(), vec![Reply::Ok])
    });
    let mut c = config(&format!("http://{addr}/act"), 8, 0.3);
    c.backoff_max_s = 0.03;
    let mut vla = RemoteVla::new(c).unwrap();
    let out = act(&mut vla);
    let server = late.join().unwrap();
    assert_eq!(out.unwrap().actions.len(), 8);
    assert_eq!(server.requests(), 1);
    assert!(vla.stats().attempts >= 2, "{:?}", vla.stats());
}

#[test]
fn a_connection_dropped_without_reply_is_retried() {
    let server = FaultyServer::start(vec![Reply::Drop, Reply::Ok]);
    let mut vla = RemoteVla::new(config(&server.url, 1, 0.3)).unwrap();
    assert_eq!(act(&mut vla).unwrap().actions[0][0], 1.0);
    assert_eq!(server.requests(), 2);
}

/// A server that answers `body` (HTTP 200) every time, called with 3 retries allowed: the error, and the
/// requests it saw (1: permanent faults are not retried).
fn permanent(body: String) -> (LoopError, usize) {
    let server = FaultyServer::start(vec![Reply::Body(body)]);
    let mut vla = RemoteVla::new(config(&server.url, 3, 0.3)).unwrap();
    let e = act(&mut vla).unwrap_err();
    assert_eq!(vla.stats().failed_calls, 1);
    (e, server.requests())
}

#[test]
fn the_string_error_is_not_retried() {
    let (e, n) = permanent("\"error\"".into());
    assert!(matches!(e, LoopError::ServerError { .. }), "{e:?}");
    assert_eq!(n, 1);
    assert!(e.to_string().contains("reply \"error\""), "{e}");
}

#[test]
fn malformed_json_is_not_retried_and_shows_what_came_back() {
    let (e, n) = permanent("{\"actions\": [[0.1, 0.2".into());
    match &e {
        LoopError::Protocol { field, message, .. } => {
            assert_eq!(field, "$");
            assert!(message.contains("not JSON"), "{message}");
            assert!(message.contains("{\"actions\": [[0.1, 0.2"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(n, 1);
    // HTML from a proxy in front of the server.
    let (e, n) = permanent("<html>Bad Gateway</html>".into());
    assert!(e.to_string().contains("<html>Bad Gateway"), "{e}");
    assert_eq!(n, 1);
}

#[test]
fn wrongly_shaped_arrays_are_not_retried() {
    let six: Vec<Value> = (0..8).map(|_| encode_f64(&[0.0; 6], &[6])).collect();
    let (e, n) = permanent(Value::Array(six).to_string());
    match &e {
        LoopError::Protocol { field, message, .. } => {
            assert_eq!(field, "actions[0]");
            assert!(message.contains("shape [6], expected [7]"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(n, 1);
    // A chunk of 5 where 8 are expected.
    let mut five = valid_chunk(0.0);
    five.as_array_mut().unwrap().truncate(5);
    let (e, n) = permanent(five.to_string());
    assert!(e.to_string().contains("5 actions, expected 8"), "{e}");
    assert_eq!(n, 1);
    // Bytes that do not fill the declared shape.
    let mut short = valid_chunk(0.0);
    short[3]["shape"] = serde_json::json!([9]);
    let (e, n) = permanent(short.to_string());
    assert!(e.to_string().contains("actions[3]"), "{e}");
    assert_eq!(n, 1);
}

#[test]
fn nan_and_infinite_actions_are_not_retried() {
    // json_numpy carries NaN in its bytes.
    let mut chunk = valid_chunk(0.0);
    chunk[6] = encode_f64(&[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0, 1.0], &[7]);
    let (e, n) = permanent(chunk.to_string());
    match &e {
        LoopError::NonFinite { what, index } => {
            assert!(what.contains("actions[6]"), "{what}");
            assert_eq!(*index, 2);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(n, 1);
    // A server without json_numpy: Python's json.dumps writes the bare words NaN / Infinity.
    let row = "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]";
    for (word, bad) in [
        ("NaN", "[0.0, NaN, 0.0, 0.0, 0.0, 0.0, 1.0]"),
        ("Infinity", "[0.0, 0.0, 0.0, 0.0, Infinity, 0.0, 1.0]"),
        ("-Infinity", "[-Infinity, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]"),
    ] {
        let body = format!("[{row}, {bad}, {}]", [row; 6].join(", "));
        let (e, n) = permanent(body);
        let text = e.to_string();
        assert!(
            text.contains(&format!("non-finite number `{word}`")),
            "{text}"
        );
        assert_eq!(n, 1);
    }
}

#[test]
fn http_4xx_and_oversized_replies_are_not_retried() {
    let server = FaultyServer::start(vec![Reply::Status(422)]);
    let mut vla = RemoteVla::new(config(&server.url, 3, 0.3)).unwrap();
    assert!(transport_message(act(&mut vla)).contains("HTTP 422"));
    assert_eq!(server.requests(), 1);
    let server = FaultyServer::start(vec![Reply::Ok]);
    let mut c = config(&server.url, 3, 0.3);
    c.max_reply_bytes = 100;
    let mut vla = RemoteVla::new(c).unwrap();
    let message = transport_message(act(&mut vla));
    assert!(message.contains("reading the reply"), "{message}");
    assert_eq!(server.requests(), 1);
}

#[test]
fn a_failed_call_then_a_good_one() {
    // The run goes on: a client whose call failed serves the next call normally.
    let server = FaultyServer::start(vec![Reply::Body("\"error\"".into()), Reply::Ok]);
    let mut vla = RemoteVla::new(config(&server.url, 0, 0.3)).unwrap();
    assert!(act(&mut vla).is_err());
    assert_eq!(act(&mut vla).unwrap().actions[0][0], 1.0);
    let s = vla.stats();
    assert_eq!((s.calls, s.attempts, s.failed_calls), (2, 2, 1));
}
