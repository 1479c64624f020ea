//! A *faulty stand-in server* for the fault tests (not OpenVLA-OFT, not the real model): an HTTP/1.1 server on
//! the loopback, one thread per connection, that answers its `i`-th `POST /act` with `script[i]` (the last
//! entry repeats) and counts the requests it has read. It stops when dropped.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::json_numpy::encode_f64;
use serde_json::Value;
use std::io::{BufReader, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the server does with one request.
#[derive(Debug, Clone)]
pub(super) enum Reply {
    /// HTTP 200 with a valid chunk of 8 actions whose first `dx` is the request's index (0-based), so a test
    /// sees which attempt got through.
    Ok,
    /// This HTTP status with a short text body.
    Status(u16),
    /// HTTP 200 with this body (the string "error", malformed JSON, a wrongly shaped array, NaN, ...).
    Body(String),
    /// Waits, then does the inner reply (a slow model).
    Delay(Duration, Box<Reply>),
    /// Reads the request and never answers (a stuck worker), until the client gives up or the server stops.
    Hang,
    /// Reads the request and closes the connection without a byte of reply (a worker that crashed).
    Drop,
}

/// A running faulty stand-in server.
pub(super) struct FaultyServer {
    /// `http://127.0.0.1:<port>/act`.
    pub(super) url: String,
    addr: SocketAddr,
    requests: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
}

impl FaultyServer {
    /// Starts on a free loopback port.
    pub(super) fn start(script: Vec<Reply>) -> Self {
        Self::start_on(
            TcpListener::bind("127.0.0.1:0").expect("bind the loopback"),
            script,
        )
    }

    /// Starts on `listener` (a test that needs a known port binds it itself).
    pub(super) fn start_on(listener: TcpListener, script: Vec<Reply>) -> Self {
        assert!(!script.is_empty(), "a script needs at least one reply");
        let addr = listener.local_addr().expect("local address");
        let requests = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (count, halt) = (requests.clone(), stop.clone());
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                if halt.load(Ordering::SeqCst) {
                    break;
                }
                let Ok(stream) = stream else { continue };
                let (count, halt, script) = (count.clone(), halt.clone(), script.clone());
                std::thread::spawn(move || serve(stream, &count, &halt, &script));
            }
        });
        Self {
            url: format!("http://{addr}/act"),
            addr,
            requests,
            stop,
        }
    }

    /// Requests read so far (whatever the reply).
    pub(super) fn requests(&self) -> usize {
        self.requests.load(Ordering::SeqCst)
    }
}

impl Drop for FaultyServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wakes the accept loop so it sees the flag.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
    }
}

/// A valid OpenVLA-OFT reply (un-normalised actions, gripper in [0, 1]) with `dx` of the first step = `tag`.
pub(super) fn valid_chunk(tag: f64) -> Value {
    Value::Array(
        (0..8)
            .map(|i| {
                let dx = if i == 0 { tag } else { 0.01 };
                encode_f64(&[dx, -0.02, 0.03, 0.0, 0.001, -0.001, 0.9], &[7])
            })
            .collect(),
    )
}

fn serve(mut stream: TcpStream, count: &AtomicUsize, halt: &AtomicBool, script: &[Reply]) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let Ok(clone) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(clone);
    // None: the wake-up connection of Drop, or a client that gave up before sending.
    let Some((request_line, _body)) = super::stand_in::read_request(&mut reader) else {
        return;
    };
    let index = count.fetch_add(1, Ordering::SeqCst);
    let mut reply = &script[index.min(script.len() - 1)];
    if !request_line.starts_with("POST /act ") {
        reply = &Reply::Status(404);
    }
    loop {
        match reply {
            Reply::Delay(d, inner) => {
                std::thread::sleep(*d);
                reply = inner;
            }
            Reply::Hang => {
                // Holds the connection open without answering until the server stops (or 5 s pass).
                let t0 = Instant::now();
                while !halt.load(Ordering::SeqCst) && t0.elapsed() < Duration::from_secs(5) {
                    std::thread::sleep(Duration::from_millis(10));
                }
                return;
            }
            Reply::Drop => return,
            Reply::Ok => return respond(&mut stream, 200, &valid_chunk(index as f64).to_string()),
            Reply::Status(s) => return respond(&mut stream, *s, "stand-in failure"),
            Reply::Body(b) => return respond(&mut stream, 200, b),
        }
    }
}

fn respond(stream: &mut TcpStream, status: u16, text: &str) {
    let _ = write!(
        stream,
        "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{text}",
        text.len()
    );
}
