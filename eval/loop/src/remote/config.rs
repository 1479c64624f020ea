//! [`RemoteVlaConfig`]: where the deploy server is, how long to wait for it and how often to retry it, and
//! the file that holds the secret it asks for.

use crate::error::LoopError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The request header that carries the shared secret (`tools/openvla_oft_server/handling.py` checks it).
pub const SECRET_HEADER: &str = "X-ProbeAct-Secret";

/// The most retries a config may ask for: beyond this a dead server would hold an episode for hours.
pub const MAX_RETRIES_LIMIT: u32 = 100;

/// Client options. Unknown keys are rejected when it is read from JSON or TOML, so a misspelt option
/// (`timeout` for `timeout_s`) is an error rather than a silent default. It holds the secret's file, never the
/// secret, so its `Debug` shows nothing to hide.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RemoteVlaConfig {
    /// The endpoint (default `http://127.0.0.1:8777/act`, deploy.py's port).
    pub url: String,
    /// Timeout of one attempt, seconds, from connecting to the end of the reply body (default 30: a 7B
    /// forward pass takes ~0.1 s on an H100, but the first call after start-up may compile kernels). A server
    /// slower than this counts as a timeout, which is a transient fault (retried).
    pub timeout_s: f64,
    /// Connection timeout of one attempt, seconds (default 5).
    pub connect_timeout_s: f64,
    /// Actions the reply must hold (default `Some(8)`, OpenVLA-OFT's `NUM_ACTIONS_CHUNK` for LIBERO); `None`
    /// accepts any non-empty chunk.
    pub chunk: Option<usize>,
    /// The camera sent as `full_image` (default `agentview`).
    pub full_image_camera: String,
    /// The camera sent as `wrist_image` (default `robot0_eye_in_hand`).
    pub wrist_image_camera: String,
    /// Rotate images by 180° before sending (default false: sim-libero's default camera orientation,
    /// `Orientation::OpenVlaOft`, already is the rotated image; set true for upright images).
    pub rotate_180: bool,
    /// Apply OpenVLA-OFT's LIBERO gripper post-processing `g ← −sign(2g − 1)` (default true).
    pub libero_gripper: bool,
    /// Largest reply accepted, bytes (default 256 MiB: raw hidden states of one layer, 256 × 4096 float32,
    /// are 4 MiB before base64). A larger reply is a permanent fault.
    pub max_reply_bytes: u64,
    /// Retries after the first attempt on a transient fault — connection refused or reset, timeout, HTTP
    /// 5xx, 408 or 429 (default 3, so 4 attempts; at most [`MAX_RETRIES_LIMIT`]). `/act` is a pure function
    /// of the request, so repeating it is safe. Permanent faults (the reply `"error"`, a malformed or
    /// wrongly shaped reply, NaN or infinite actions, HTTP 3xx or 4xx) are never retried.
    pub max_retries: u32,
    /// Wait before the first retry, seconds (default 0.5: long enough for a restarting uvicorn to bind).
    pub backoff_initial_s: f64,
    /// Factor by which the wait grows with each further retry (default 2, at least 1).
    pub backoff_factor: f64,
    /// Longest wait between two attempts, seconds (default 8).
    pub backoff_max_s: f64,
    /// A file holding the shared secret the server was started with (`server.py --secret_file`), sent as the
    /// header [`SECRET_HEADER`] on every request (default none: no header). The file's contents, stripped of
    /// surrounding whitespace, are the secret: one line of printable ASCII. It is read once, by
    /// [`RemoteVla::new`](super::RemoteVla::new); an unreadable, empty or non-printable file is an error
    /// naming the file. The secret never appears in an error, a `Debug` output or a log. Over plain `http://`
    /// the header travels in the clear: across machines, reach the server through an SSH tunnel.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub secret_file: Option<PathBuf>,
}

impl Default for RemoteVlaConfig {
    fn default() -> Self {
        Self {
            url: "http://127.0.0.1:8777/act".into(),
            timeout_s: 30.0,
            connect_timeout_s: 5.0,
            chunk: Some(8),
            full_image_camera: crate::policy::cameras::AGENTVIEW.into(),
            wrist_image_camera: crate::policy::cameras::EYE_IN_HAND.into(),
            rotate_180: false,
            libero_gripper: true,
            max_reply_bytes: 256 << 20,
            max_retries: 3,
            backoff_initial_s: 0.5,
            backoff_factor: 2.0,
            backoff_max_s: 8.0,
            secret_file: None,
        }
    }
}

/// The shared secret of a policy server, ready to send as the [`SECRET_HEADER`] value. Its `Debug` hides it.
#[derive(Clone)]
pub(crate) struct Secret(ureq::http::HeaderValue);

impl Secret {
    /// The header value (marked sensitive, so the `http` crate's own `Debug` hides it too).
    pub(crate) fn header(&self) -> &ureq::http::HeaderValue {
        &self.0
    }
}

impl fmt::Debug for Secret {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Secret(<redacted>)")
    }
}

/// The secret in `path`: its contents stripped of surrounding whitespace, printable ASCII (what a header
/// carries unchanged; `handling.py` reads the server's copy by the same rule).
///
/// # Errors
/// [`LoopError::Io`] when the file cannot be read, [`LoopError::Config`] (`secret_file`, naming the file, not
/// its contents) when it is empty after stripping or holds anything but printable ASCII.
pub(crate) fn read_secret(path: &Path) -> Result<Secret, LoopError> {
    let bytes = std::fs::read(path).map_err(|source| LoopError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |what: &str| config_err("secret_file", format!("{} {what}", path.display()));
    let text = std::str::from_utf8(&bytes)
        .ok()
        .filter(|t| t.is_ascii())
        .ok_or_else(|| bad("holds non-ASCII bytes; use one line of printable ASCII"))?;
    let secret = text.trim();
    if secret.is_empty() {
        return Err(bad("is empty: it must hold the server's secret"));
    }
    if !secret.bytes().all(|b| (b' '..=b'~').contains(&b)) {
        return Err(bad(
            "holds control characters; use one line of printable ASCII",
        ));
    }
    let mut value = ureq::http::HeaderValue::from_str(secret)
        .map_err(|_| bad("is not a valid header value"))?;
    value.set_sensitive(true);
    Ok(Secret(value))
}

fn config_err(field: &str, reason: String) -> LoopError {
    LoopError::Config {
        field: field.into(),
        reason,
    }
}

/// `v` as a positive duration.
pub(crate) fn secs(field: &str, v: f64) -> Result<Duration, LoopError> {
    if v.is_finite() && v > 0.0 {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(config_err(
            field,
            format!("{v} is not a positive number of seconds"),
        ))
    }
}

impl RemoteVlaConfig {
    /// Checks every field: an http:// URL, positive finite timeouts, a chunk of at least 1, retries within
    /// [`MAX_RETRIES_LIMIT`], a non-negative initial wait no longer than the longest one, a factor ≥ 1.
    pub fn validate(&self) -> Result<(), LoopError> {
        if !(self.url.starts_with("http://") || self.url.starts_with("https://")) {
            return Err(config_err(
                "url",
                format!("{:?} is not an http:// URL", self.url),
            ));
        }
        if self.chunk == Some(0) {
            return Err(config_err("chunk", "must be at least 1".into()));
        }
        secs("timeout_s", self.timeout_s)?;
        secs("connect_timeout_s", self.connect_timeout_s)?;
        if self.max_retries > MAX_RETRIES_LIMIT {
            return Err(config_err(
                "max_retries",
                format!("{} is more than {MAX_RETRIES_LIMIT}", self.max_retries),
            ));
        }
        if !(self.backoff_max_s.is_finite() && self.backoff_max_s >= 0.0) {
            return Err(config_err(
                "backoff_max_s",
                format!(
                    "{} is not a non-negative number of seconds",
                    self.backoff_max_s
                ),
            ));
        }
        if !(self.backoff_initial_s.is_finite()
            && (0.0..=self.backoff_max_s).contains(&self.backoff_initial_s))
        {
            return Err(config_err(
                "backoff_initial_s",
                format!(
                    "{} is not a number of seconds in [0, backoff_max_s = {}]",
                    self.backoff_initial_s, self.backoff_max_s
                ),
            ));
        }
        if !(self.backoff_factor.is_finite() && self.backoff_factor >= 1.0) {
            return Err(config_err(
                "backoff_factor",
                format!("{} is not a finite number ≥ 1", self.backoff_factor),
            ));
        }
        Ok(())
    }

    /// The wait before retry `retry` (1 for the first retry):
    /// `min(backoff_initial_s · backoff_factor^(retry − 1), backoff_max_s)`; zero for `retry == 0`.
    /// Deterministic (no jitter), so a run's timing can be reasoned about; on a validated config.
    pub fn backoff(&self, retry: u32) -> Duration {
        if retry == 0 {
            return Duration::ZERO;
        }
        // powi saturates to +inf for large exponents; min() then caps it.
        let exp = i32::try_from(retry - 1).unwrap_or(i32::MAX);
        let s = (self.backoff_initial_s * self.backoff_factor.powi(exp)).min(self.backoff_max_s);
        Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::ZERO)
    }

    /// An upper bound on one `act` call's network time, seconds: every attempt runs to its timeout and every
    /// wait is taken, `(max_retries + 1) · timeout_s + Σ backoff`. What a job scheduler should allow per call.
    pub fn worst_case_call_s(&self) -> f64 {
        let waits: f64 = (1..=self.max_retries)
            .map(|r| self.backoff(r).as_secs_f64())
            .sum();
        f64::from(self.max_retries + 1) * self.timeout_s + waits
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn defaults_are_valid_and_documented_values() {
        let c = RemoteVlaConfig::default();
        c.validate().unwrap();
        assert_eq!(c.max_retries, 3);
        let waits: Vec<f64> = (0..5).map(|r| c.backoff(r).as_secs_f64()).collect();
        assert_eq!(waits, vec![0.0, 0.5, 1.0, 2.0, 4.0]);
        assert_eq!(c.backoff(10).as_secs_f64(), 8.0);
        assert_eq!(c.worst_case_call_s(), 4.0 * 30.0 + 3.5);
    }

    #[test]
    fn json_with_defaults_and_unknown_keys() {
        let c: RemoteVlaConfig =
            serde_json::from_str(r#"{"url": "http://gpu:8777/act", "max_retries": 5}"#).unwrap();
        assert_eq!((c.max_retries, c.timeout_s), (5, 30.0));
        let e = serde_json::from_str::<RemoteVlaConfig>(r#"{"timeout": 3}"#).unwrap_err();
        assert!(e.to_string().contains("unknown field `timeout`"), "{e}");
    }

    #[test]
    fn secret_file_round_trips_and_defaults_to_none() {
        let c: RemoteVlaConfig =
            toml::from_str("secret_file = \"/etc/probeact/secret\"\n").unwrap();
        assert_eq!(c.secret_file, Some(PathBuf::from("/etc/probeact/secret")));
        assert_eq!(
            toml::from_str::<RemoteVlaConfig>(&toml::to_string(&c).unwrap()).unwrap(),
            c
        );
        let d = RemoteVlaConfig::default();
        assert_eq!(d.secret_file, None);
        assert!(!toml::to_string(&d).unwrap().contains("secret_file"));
    }

    #[test]
    fn each_bad_field_is_named() {
        let field = |c: RemoteVlaConfig| match c.validate() {
            Err(LoopError::Config { field, .. }) => field,
            other => panic!("expected a config error, got {other:?}"),
        };
        let d = RemoteVlaConfig::default;
        assert_eq!(
            field(RemoteVlaConfig {
                url: "gpu:8777".into(),
                ..d()
            }),
            "url"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                chunk: Some(0),
                ..d()
            }),
            "chunk"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                timeout_s: f64::NAN,
                ..d()
            }),
            "timeout_s"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                connect_timeout_s: 0.0,
                ..d()
            }),
            "connect_timeout_s"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                max_retries: 101,
                ..d()
            }),
            "max_retries"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                backoff_max_s: -1.0,
                ..d()
            }),
            "backoff_max_s"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                backoff_initial_s: 9.0,
                ..d()
            }),
            "backoff_initial_s"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                backoff_factor: 0.5,
                ..d()
            }),
            "backoff_factor"
        );
        assert_eq!(
            field(RemoteVlaConfig {
                backoff_factor: f64::INFINITY,
                ..d()
            }),
            "backoff_factor"
        );
    }

    proptest! {
        /// Waits never shrink from one retry to the next, start at backoff_initial_s and never pass
        /// backoff_max_s.
        #[test]
        fn backoff_is_monotone_and_capped(
            initial in 0.0f64..2.0, extra in 0.0f64..10.0, factor in 1.0f64..5.0, retries in 1u32..100,
        ) {
            let c = RemoteVlaConfig {
                backoff_initial_s: initial,
                backoff_max_s: initial + extra,
                backoff_factor: factor,
                max_retries: retries,
                ..Default::default()
            };
            c.validate().unwrap();
            prop_assert!((c.backoff(1).as_secs_f64() - initial).abs() < 1e-9);
            for r in 1..retries {
                prop_assert!(c.backoff(r) <= c.backoff(r + 1));
                prop_assert!(c.backoff(r + 1).as_secs_f64() <= initial + extra + 1e-9);
            }
            let bound = c.worst_case_call_s();
            prop_assert!(bound >= f64::from(retries + 1) * c.timeout_s);
            prop_assert!(bound <= f64::from(retries + 1) * c.timeout_s + f64::from(retries) * (initial + extra) + 1e-6);
        }
    }
}
