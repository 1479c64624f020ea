//! [`StandInServer`]: a local stand-in for a policy server, for tests: it speaks HTTP/1.1 on the loopback and
//! answers every `POST` with what a handler makes of the request's JSON body. It is not OpenVLA-OFT; a test
//! that uses it says so, and its handler decides how faithfully it answers as OpenVLA-OFT would.

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use serde_json::Value;

/// The handler: the request's JSON body in, (HTTP status, reply body) out.
pub type Handler = dyn Fn(&Value) -> (u16, String) + Send + Sync + 'static;

/// A stand-in policy server on `127.0.0.1`, one thread per connection, stopped when dropped.
pub struct StandInServer {
    url: String,
    stop: Arc<AtomicBool>,
    addr: std::net::SocketAddr,
}

impl StandInServer {
    /// Starts serving on a free loopback port.
    ///
    /// # Errors
    /// When the loopback cannot be bound.
    pub fn start(
        handler: impl Fn(&Value) -> (u16, String) + Send + Sync + 'static,
    ) -> std::io::Result<Self> {
        let listener = TcpListener::bind("127.0.0.1:0")?;
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let handler: Arc<Handler> = Arc::new(handler);
        let flag = Arc::clone(&stop);
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                if flag.load(Ordering::SeqCst) {
                    break;
                }
                let Ok(stream) = stream else { continue };
                let handler = Arc::clone(&handler);
                std::thread::spawn(move || serve(stream, &*handler));
            }
        });
        Ok(Self {
            url: format!("http://{addr}/act"),
            stop,
            addr,
        })
    }

    /// The endpoint, `http://127.0.0.1:<port>/act`.
    pub fn url(&self) -> &str {
        &self.url
    }
}

impl Drop for StandInServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wakes the accept loop so that it sees the flag.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
    }
}

/// Answers the requests of one connection until the client closes it.
fn serve(stream: TcpStream, handler: &Handler) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(60)));
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    while let Some((_request_line, body)) = read_request(&mut reader) {
        let (status, reply) = match serde_json::from_slice::<Value>(&body) {
            Ok(v) => handler(&v),
            Err(e) => (400, format!("\"bad request: {e}\"")),
        };
        let head = format!(
            "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
            reply.len()
        );
        if writer.write_all(head.as_bytes()).is_err() || writer.write_all(reply.as_bytes()).is_err()
        {
            return;
        }
    }
}

/// Reads one HTTP/1.1 request: its request line (`POST /act HTTP/1.1`) and its body (`Content-Length`
/// bytes). `None` when the client closed the connection or sent a short body.
pub(crate) fn read_request(reader: &mut impl BufRead) -> Option<(String, Vec<u8>)> {
    let mut request_line = String::new();
    if reader.read_line(&mut request_line).unwrap_or(0) == 0 {
        return None;
    }
    let mut length = 0usize;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).unwrap_or(0) == 0 {
            return None;
        }
        if line == "\r\n" || line == "\n" {
            break;
        }
        if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
            length = v.trim().parse().unwrap_or(0);
        }
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).ok()?;
    Some((request_line, body))
}
