//! [`RemoteVla`]: a client for OpenVLA-OFT's deploy server (`vla-scripts/deploy.py`), the policy a user runs on
//! their own GPU (`tools/openvla_oft_server/` adds hidden states to its reply).
//!
//! Protocol (`shared/LIBERO_NOTES.md`, "OpenVLA-OFT deploy protocol"):
//! - request: `POST /act` with a JSON object whose arrays are [`json_numpy`] objects: `full_image` (uint8
//!   H×W×3, the agentview image rotated 180°), `wrist_image` (likewise, the hand camera), `state` (`float64[8]`:
//!   grip-site position, hand axis-angle, two finger joints) and `instruction` (a string);
//! - reply: a list of 8 arrays of 7 floats (un-normalised actions; the gripper in the training data's
//!   convention, 1 = open, 0 = close), or the string `"error"` with HTTP 200 when the server failed. A server
//!   that double-encodes (`{"encoded": ...}` requests) replies with a JSON string holding the JSON text; that is
//!   decoded too;
//! - extension (our wrapper): the reply may instead be an object `{"actions": [...], "hidden_states": A,
//!   "hidden_layer": ℓ}` where `A` is `R×C×D` (image patch tokens pooled to an R×C grid, 4×4 by default) or
//!   `T×D` (raw patch tokens, `T` a square), or a list of such arrays with `hidden_layer` a list of layers;
//!   with `"hidden_layout": {"images": [{"start", "rows", "cols"}, …], "language": [start, len] | null}` the
//!   arrays are whole token sequences `T×D` (images, instruction, action queries) laid out as it says, so a
//!   probe can pool any of them (the last token, the instruction) as it does in process.
//!
//! The client post-processes the gripper as OpenVLA-OFT's LIBERO client does (`normalize_gripper_action` with
//! `binarize=True`, then `invert_gripper_action`): `g ← −sign(2g − 1)`, so LIBERO gets −1 open / +1 close.

//!
//! Faults (module `retry`): a transient fault (connection refused or reset, a timeout — a server slower than
//! `timeout_s` is one —, HTTP 5xx, 408, 429) is retried up to `max_retries` times with exponential backoff;
//! a permanent one (the string `"error"`, a malformed or wrongly shaped reply, NaN or infinite actions,
//! HTTP 3xx or 4xx, a reply over `max_reply_bytes`) is returned at once. Either way the error names what came
//! back: retries run out as [`LoopError::Unavailable`] (the attempts, the last fault and the other faults
//! seen); a permanent fault is its own variant (`ServerError`, `Protocol` — HTTP 3xx included —, `NonFinite`,
//! `Transport` for HTTP 4xx).
//!
//! Access: with [`RemoteVlaConfig::secret_file`] every request carries the server's shared secret in the
//! header [`SECRET_HEADER`]; a server that wants one and gets none (or a wrong one) answers HTTP 401, a
//! permanent `Transport` fault. The client never follows a redirect (it would carry the secret and the
//! observation to wherever the `Location` points): any HTTP 3xx is a permanent [`LoopError::Protocol`] fault
//! naming the status and the `Location`.

mod config;
pub mod json_numpy;
mod reply;
mod retry;
pub mod stand_in;

pub use config::{RemoteVlaConfig, MAX_RETRIES_LIMIT, SECRET_HEADER};

use crate::error::{check_finite, LoopError, PolicyError};
use crate::policy::{CameraImage, Observation, Policy, PolicyOutput};
use config::{read_secret, secs, Secret};
use retry::{transient_status, transient_ureq, with_retries, Fault};
use serde_json::{Map, Value};

/// What a client has done so far: for run logs and the fault tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RemoteStats {
    /// `act` calls that reached the network (a request was built and sent at least once).
    pub calls: u64,
    /// HTTP attempts over all calls, retries included.
    pub attempts: u64,
    /// Calls that ended in an error (after their retries, if any).
    pub failed_calls: u64,
}

/// The OpenVLA-OFT deploy-server client. Its `Debug` shows the config and the counts, never the secret.
pub struct RemoteVla {
    config: RemoteVlaConfig,
    agent: ureq::Agent,
    stats: RemoteStats,
    secret: Option<Secret>,
}

impl std::fmt::Debug for RemoteVla {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemoteVla")
            .field("config", &self.config)
            .field("secret", &self.secret)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl RemoteVla {
    /// A client for `config.url`; checks the config ([`RemoteVlaConfig::validate`]) and reads the secret file
    /// if one is named, but does not connect.
    ///
    /// # Errors
    /// [`LoopError::Config`] for an invalid option or an empty (or non-printable) secret file,
    /// [`LoopError::Io`] for an unreadable one; both name the file, never the secret.
    pub fn new(config: RemoteVlaConfig) -> Result<Self, LoopError> {
        config.validate()?;
        let secret = config.secret_file.as_deref().map(read_secret).transpose()?;
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_global(Some(secs("timeout_s", config.timeout_s)?))
            .timeout_connect(Some(secs("connect_timeout_s", config.connect_timeout_s)?))
            .http_status_as_error(false)
            // A 3xx comes back as it is (and is refused in `attempt`): never re-sent elsewhere.
            .max_redirects(0)
            // The server sits beside the GPU on the user's network: no proxy from the environment.
            .proxy(None)
            .build()
            .into();
        Ok(Self {
            config,
            agent,
            stats: RemoteStats::default(),
            secret,
        })
    }

    /// Counts of calls, attempts and failures since the client was made.
    pub fn stats(&self) -> RemoteStats {
        self.stats
    }

    /// The options.
    pub fn config(&self) -> &RemoteVlaConfig {
        &self.config
    }

    /// The request body for one observation: the cameras named by [`RemoteVlaConfig::full_image_camera`]
    /// and [`RemoteVlaConfig::wrist_image_camera`], the proprioception and the instruction.
    ///
    /// # Errors
    /// [`LoopError::MissingInput`] for an absent camera, [`LoopError::Shape`] for a wrong image buffer,
    /// [`LoopError::NonFinite`] for a NaN in the state.
    pub fn request_body(&self, obs: &Observation<'_>) -> Result<Value, LoopError> {
        let full = obs.require_image("RemoteVla", &self.config.full_image_camera)?;
        let wrist = obs.require_image("RemoteVla", &self.config.wrist_image_camera)?;
        check_finite("state", obs.proprio)?;
        let mut body = Map::new();
        body.insert("full_image".into(), self.image(full));
        body.insert("wrist_image".into(), self.image(wrist));
        body.insert(
            "state".into(),
            json_numpy::encode_f64(obs.proprio, &[obs.proprio.len()]),
        );
        body.insert(
            "instruction".into(),
            Value::String(obs.instruction.to_string()),
        );
        Ok(Value::Object(body))
    }

    /// One checked image as a json_numpy `uint8 H×W×3` array, rotated if configured.
    fn image(&self, img: &CameraImage<'_>) -> Value {
        let shape = [img.height, img.width, 3];
        if !self.config.rotate_180 {
            return json_numpy::encode_u8(img.rgb, &shape);
        }
        // A 180° rotation of a row-major image reverses the pixel order.
        let rotated: Vec<u8> = img.rgb.chunks_exact(3).rev().flatten().copied().collect();
        json_numpy::encode_u8(&rotated, &shape)
    }
}

impl RemoteVla {
    /// One HTTP exchange: the reply text of a 2xx answer, or the classified fault.
    fn attempt(&self, body: &str) -> Result<String, Fault> {
        let url = &self.config.url;
        let classify = |e: ureq::Error, during: &str| {
            let message = format!("{during}: {e}");
            if transient_ureq(&e) {
                Fault::Transient(message)
            } else {
                Fault::Permanent(LoopError::Transport {
                    url: url.clone(),
                    message,
                })
            }
        };
        let mut request = self
            .agent
            .post(url)
            .header("Content-Type", "application/json");
        if let Some(secret) = &self.secret {
            request = request.header(SECRET_HEADER, secret.header().clone());
        }
        let mut resp = request
            .send(body)
            .map_err(|e| classify(e, "sending the request"))?;
        let status = resp.status();
        if status.is_redirection() {
            let location = resp
                .headers()
                .get("location")
                .map_or("no Location".into(), |v| {
                    snippet(&String::from_utf8_lossy(v.as_bytes()))
                });
            return Err(Fault::Permanent(LoopError::Protocol {
                url: url.clone(),
                field: "status".into(),
                message: format!(
                    "HTTP {status} redirect to {location}, not followed (the client never follows a \
                     redirect; point `url` at the server itself)"
                ),
            }));
        }
        let text = resp
            .body_mut()
            .with_config()
            .limit(self.config.max_reply_bytes)
            .read_to_string()
            .map_err(|e| classify(e, "reading the reply"))?;
        if status.is_success() {
            return Ok(text);
        }
        let mut message = format!("HTTP {status}: {}", snippet(&text));
        if status.as_u16() == 401 {
            message.push_str(if self.secret.is_some() {
                " (the server refused the secret from `secret_file`)"
            } else {
                " (the server wants a shared secret: set `secret_file` to the file it was started with)"
            });
        }
        if transient_status(status.as_u16()) {
            Err(Fault::Transient(message))
        } else {
            Err(Fault::Permanent(LoopError::Transport {
                url: url.clone(),
                message,
            }))
        }
    }
}

impl Policy for RemoteVla {
    /// Sends the observation, retrying transient faults (see [`RemoteVlaConfig::max_retries`]); a reply that
    /// arrives but is wrong is never retried.
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        let body = self.request_body(obs)?.to_string();
        self.stats.calls += 1;
        let sent = with_retries(&self.config, std::thread::sleep, |_| self.attempt(&body));
        let result = match sent {
            Ok((text, attempts)) => {
                self.stats.attempts += u64::from(attempts);
                self.parse_reply(&text)
            }
            Err(gave_up) => {
                self.stats.attempts += u64::from(gave_up.attempts);
                Err(gave_up.error)
            }
        };
        if result.is_err() {
            self.stats.failed_calls += 1;
        }
        result
    }
}

/// numpy's `sign`: −1, 0 or +1.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The first 120 characters of `s`, for messages.
fn snippet(s: &str) -> String {
    let mut out: String = s.chars().take(120).collect();
    if s.chars().count() > 120 {
        out.push('…');
    }
    out
}

#[cfg(test)]
mod fault_tests;
#[cfg(test)]
mod faulty_server;
#[cfg(test)]
mod tests;
