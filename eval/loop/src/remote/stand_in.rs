//! [`StandInServer`]: a local stand-in for a policy server, for tests: it speaks HTTP/1.1 on the loopback and
//! answers every `POST` with what a handler makes of the request's JSON body (another method: 405). It is
//! not OpenVLA-OFT; a test that uses it says so, and its handler decides how faithfully it answers as
//! OpenVLA-OFT would. Started with [`StandInServer::start_with_secret`], it refuses a request without the
//! shared secret in [`SECRET_HEADER`] with HTTP 401 before the handler sees it, as
//! `tools/openvla_oft_server/handling.py` does.

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use serde_json::Value;

use super::config::SECRET_HEADER;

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
        Self::serve_on_loopback(None, Arc::new(handler))
    }

    /// Starts serving on a free loopback port, answering only requests whose [`SECRET_HEADER`] is `secret`;
    /// any other gets HTTP 401 and a JSON error, and the handler is not called.
    ///
    /// # Errors
    /// When the loopback cannot be bound.
    pub fn start_with_secret(
        secret: &str,
        handler: impl Fn(&Value) -> (u16, String) + Send + Sync + 'static,
    ) -> std::io::Result<Self> {
        Self::serve_on_loopback(Some(secret.trim().to_string()), Arc::new(handler))
    }

    fn serve_on_loopback(secret: Option<String>, handler: Arc<Handler>) -> std::io::Result<Self> {
        let listener = TcpListener::bind("127.0.0.1:0")?;
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let secret: Arc<Option<String>> = Arc::new(secret);
        let flag = Arc::clone(&stop);
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                if flag.load(Ordering::SeqCst) {
                    break;
                }
                let Ok(stream) = stream else { continue };
                let (handler, secret) = (Arc::clone(&handler), Arc::clone(&secret));
                std::thread::spawn(move || serve(stream, &*handler, secret.as_deref()));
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
fn serve(stream: TcpStream, handler: &Handler, secret: Option<&str>) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(60)));
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    while let Some(request) = read_request_with_headers(&mut reader) {
        let authorized = secret.is_none_or(|s| {
            let sent: Vec<&str> = request.header_values(SECRET_HEADER).collect();
            sent.len() == 1 && sent[0] == s
        });
        let (status, reply) = if !authorized {
            (
                401,
                format!("{{\"error\": \"unauthorized: missing or wrong {SECRET_HEADER} header\"}}"),
            )
        } else if !request.request_line.starts_with("POST ") {
            (405, "{\"error\": \"method not allowed\"}".to_string())
        } else {
            match serde_json::from_slice::<Value>(&request.body) {
                Ok(v) => handler(&v),
                Err(e) => (400, format!("\"bad request: {e}\"")),
            }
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

/// One HTTP/1.1 request as [`read_request_with_headers`] reads it.
pub(crate) struct Request {
    /// `POST /act HTTP/1.1`, line ending included.
    pub(crate) request_line: String,
    /// The header lines as (name, value), value trimmed, in order.
    pub(crate) headers: Vec<(String, String)>,
    /// `Content-Length` bytes.
    pub(crate) body: Vec<u8>,
}

impl Request {
    /// The values of header `name` (case-insensitive), in order.
    pub(crate) fn header_values<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.headers
            .iter()
            .filter(move |(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// Reads one HTTP/1.1 request: its request line (`POST /act HTTP/1.1`) and its body (`Content-Length`
/// bytes). `None` when the client closed the connection or sent a short body.
#[cfg(test)]
pub(crate) fn read_request(reader: &mut impl BufRead) -> Option<(String, Vec<u8>)> {
    read_request_with_headers(reader).map(|r| (r.request_line, r.body))
}

/// [`read_request`] with the headers kept.
pub(crate) fn read_request_with_headers(reader: &mut impl BufRead) -> Option<Request> {
    let mut request_line = String::new();
    if reader.read_line(&mut request_line).unwrap_or(0) == 0 {
        return None;
    }
    let mut headers = Vec::new();
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).unwrap_or(0) == 0 {
            return None;
        }
        if line == "\r\n" || line == "\n" {
            break;
        }
        if let Some((name, value)) = line.split_once(':') {
            headers.push((name.trim().to_string(), value.trim().to_string()));
        }
    }
    let length = headers
        .iter()
        .find(|(n, _)| n.eq_ignore_ascii_case("content-length"))
        .map_or(0, |(_, v)| v.parse().unwrap_or(0));
    let mut body = vec![0; length];
    reader.read_exact(&mut body).ok()?;
    Some(Request {
        request_line,
        headers,
        body,
    })
}
