//! The client against the faulty stand-in server: every fault of issue 9, each retried or not as it should be,
//! with the attempts counted on both sides; and issue 16's access faults (the shared secret, redirects). Timeouts are 150–400 ms and waits 10–40 ms, so the suite stays fast.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::faulty_server::{valid_chunk, FaultyServer, Reply};
use super::json_numpy::encode_f64;
use super::stand_in::{read_request, StandInServer};
use super::tests::{images, obs, PROPRIO};
use super::*;
use std::io::{BufReader, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering::SeqCst};
use std::sync::Arc;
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

/// A file in the system's temporary folder, removed when dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str, contents: &str) -> Self {
        let path =
            std::env::temp_dir().join(format!("probeact-loop-{}-{name}", std::process::id()));
        std::fs::write(&path, contents).unwrap();
        Self(path)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

const SECRET: &str = "Zq7-shared_secret.of~the-gpu-host";

/// A stand-in (not OpenVLA-OFT) that wants [`SECRET`], and the count of requests its handler got.
fn guarded() -> (StandInServer, Arc<AtomicUsize>) {
    let seen = Arc::new(AtomicUsize::new(0));
    let count = Arc::clone(&seen);
    let server = StandInServer::start_with_secret(SECRET, move |_| {
        count.fetch_add(1, SeqCst);
        (200, valid_chunk(0.0).to_string())
    })
    .unwrap();
    (server, seen)
}

/// A client of `url` with 3 retries allowed and `secret_file`.
fn with_secret(url: &str, secret_file: Option<&Path>) -> Result<RemoteVla, LoopError> {
    RemoteVla::new(RemoteVlaConfig {
        secret_file: secret_file.map(Path::to_path_buf),
        ..config(url, 3, 0.3)
    })
}

#[test]
fn with_the_secret_file_the_guarded_stand_in_answers_every_request() {
    let (server, seen) = guarded();
    let file = TempFile::new("secret-ok", &format!("  {SECRET}\n"));
    let mut vla = with_secret(server.url(), Some(&file.0)).unwrap();
    assert_eq!(act(&mut vla).unwrap().actions.len(), 8);
    assert_eq!(act(&mut vla).unwrap().actions.len(), 8);
    assert_eq!(seen.load(SeqCst), 2);
}

#[test]
fn without_the_secret_the_error_names_http_401_and_is_not_retried() {
    let (server, seen) = guarded();
    let mut vla = with_secret(server.url(), None).unwrap();
    let message = transport_message(act(&mut vla));
    assert!(message.contains("HTTP 401"), "{message}");
    assert!(message.contains("set `secret_file`"), "{message}");
    assert_eq!((seen.load(SeqCst), vla.stats().attempts), (0, 1));
}

#[test]
fn the_secret_is_in_no_error_or_debug_output() {
    let (server, seen) = guarded();
    // A wrong secret (SECRET is its prefix, so one search covers both): refused, and shown nowhere.
    let wrong = TempFile::new("secret-wrong", &format!("{SECRET}-but-wrong"));
    let mut vla = with_secret(server.url(), Some(&wrong.0)).unwrap();
    let e = act(&mut vla).unwrap_err();
    let shown = format!("{e} | {e:?} | {vla:?} | {:?}", vla.config());
    assert!(
        shown.contains("HTTP 401") && shown.contains("refused the secret"),
        "{shown}"
    );
    assert!(shown.contains("redacted"), "{shown}");
    assert!(!shown.contains(SECRET), "{shown}");
    assert_eq!(seen.load(SeqCst), 0);
    // The right one, in a client's Debug.
    let right = TempFile::new("secret-right", SECRET);
    let vla = with_secret(server.url(), Some(&right.0)).unwrap();
    assert!(!format!("{vla:?}").contains(SECRET), "{vla:?}");
    // A file that is not one line: the error names the file, not what it holds.
    let two = TempFile::new("secret-two-lines", &format!("{SECRET}\nsecond line"));
    let e = with_secret(server.url(), Some(&two.0)).unwrap_err();
    let shown = format!("{e} | {e:?}");
    assert!(shown.contains(&two.0.display().to_string()), "{shown}");
    assert!(
        !shown.contains(SECRET) && !shown.contains("second line"),
        "{shown}"
    );
}

#[test]
fn an_empty_or_missing_secret_file_is_an_error_naming_it() {
    for (name, contents) in [("secret-empty", ""), ("secret-blank", " \n\t\r\n")] {
        let file = TempFile::new(name, contents);
        let e = with_secret("http://127.0.0.1:1/act", Some(&file.0)).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, LoopError::Config { .. }), "{e:?}");
        assert!(
            text.contains("secret_file") && text.contains("is empty"),
            "{text}"
        );
        assert!(text.contains(&file.0.display().to_string()), "{text}");
    }
    let missing = std::env::temp_dir().join(format!("probeact-loop-{}-absent", std::process::id()));
    match with_secret("http://127.0.0.1:1/act", Some(&missing)) {
        Err(LoopError::Io { path, .. }) => assert_eq!(path, missing),
        other => panic!("expected an I/O error naming the file, got {other:?}"),
    }
}

#[test]
fn a_redirect_is_not_followed_and_its_target_gets_no_connection() {
    // The target: a second listener that must never be connected to (it would get the secret and the
    // observation).
    let target = TcpListener::bind("127.0.0.1:0").unwrap();
    target.set_nonblocking(true).unwrap();
    let location = format!("http://{}/act", target.local_addr().unwrap());
    let redirector = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/act", redirector.local_addr().unwrap());
    let head = format!(
        "HTTP/1.1 302 Found\r\nLocation: {location}\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
    );
    let redirecting = std::thread::spawn(move || {
        let (mut stream, _) = redirector.accept().unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let mut reader = BufReader::new(stream.try_clone().unwrap());
        let (request_line, _) = read_request(&mut reader).unwrap();
        stream.write_all(head.as_bytes()).unwrap();
        request_line
    });
    let file = TempFile::new("secret-redirect", SECRET);
    let mut vla = with_secret(&url, Some(&file.0)).unwrap();
    let e = act(&mut vla).unwrap_err();
    assert!(redirecting.join().unwrap().starts_with("POST /act "));
    match &e {
        LoopError::Protocol { field, message, .. } => {
            assert_eq!(field, "status");
            assert!(message.contains("HTTP 302"), "{message}");
            assert!(message.contains(&location), "{message}");
            assert!(message.contains("not followed"), "{message}");
        }
        other => panic!("expected a protocol error, got {other:?}"),
    }
    // Permanent: one attempt, no retry.
    assert_eq!(vla.stats().attempts, 1);
    let t0 = Instant::now();
    while t0.elapsed() < 300 * MS {
        match target.accept() {
            Ok((_, from)) => panic!("the redirect's target got a connection from {from}"),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(10 * MS),
            Err(e) => panic!("accept on the target: {e}"),
        }
    }
}
