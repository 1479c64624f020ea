//! The one place that makes a policy from the command line's choice: `--policy bc|expert|remote` with its
//! options ([`PolicyArgs`], flattened into every command that runs a policy: `eval`, `demo`, `video`,
//! `collect-probe-data`).

use std::path::{Path, PathBuf};

use clap::Args;
use nalgebra::Vector3;

use super::bc::BcPolicy;
use super::expert::{ExpertConfig, ExpertFault, MemoryTrap, ScriptedExpert};
use super::remote::{RemoteVla, RemoteVlaConfig};
use super::Policy;
use crate::error::EvalError;

/// The default camera resolution a remote policy gets (OpenVLA-OFT's `env_img_res`).
pub const REMOTE_IMAGE_SIZE: u32 = 256;

/// Which policy runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PolicyKind {
    /// The built-in behaviour-cloned VLA (`--weights`).
    Bc,
    /// The scripted expert (privileged; no hidden states, so the chain needs `--oracle`).
    Expert,
    /// A VLA behind an OpenVLA-OFT deploy server (`--url`), e.g. `tools/openvla_oft_server/server.py`.
    Remote,
}

/// The policy flags every command that runs episodes shares.
#[derive(Debug, Clone, Args)]
pub struct PolicyArgs {
    /// The policy: `bc` (the built-in BcPolicy, `--weights`), `expert` (the scripted expert) or `remote` (an
    /// OpenVLA-OFT deploy server at `--url`).
    #[arg(long, value_enum, default_value = "bc")]
    pub policy: PolicyKind,
    /// BcPolicy weights (default: the command's own, the shipped weights where it has them).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// `remote`: the server's endpoint (default `http://127.0.0.1:8777/act`, deploy.py's port).
    #[arg(long)]
    pub url: Option<String>,
    /// `remote`: seconds one request may take, reply included (default 30).
    #[arg(long)]
    pub timeout: Option<f64>,
    /// `remote`: retries of a transient fault (refused, reset, timeout, HTTP 5xx/408/429), with backoff
    /// (default 3).
    #[arg(long)]
    pub retries: Option<u32>,
    /// `remote`: the camera resolution rendered and sent, pixels (OpenVLA-OFT's LIBERO client: 256).
    #[arg(long, default_value_t = REMOTE_IMAGE_SIZE)]
    pub image_size: u32,
    /// `remote`: the client's options as a TOML file (`RemoteVlaConfig`; camera names, chunk length,
    /// rotation, backoff); `--url`, `--timeout`, `--retries` and `--secret-file`, when given, override it.
    #[arg(long)]
    pub remote_config: Option<PathBuf>,
    /// `remote`: a file holding the server's shared secret (`server.py --secret_file`), sent as the
    /// `X-ProbeAct-Secret` header on every request (`RemoteVlaConfig::secret_file`).
    #[arg(long)]
    pub secret_file: Option<PathBuf>,
    /// Scripted expert only: shift every grasp point by this vector, metres (`dx,dy,dz`): a phantom grasp.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub expert_grasp_offset: Option<Vec<f64>>,
    /// Scripted expert only: the memory-trap fault with this seed (a model of the paper's premise: drawn to a
    /// memorised point 6–15 cm off the object, falling back to the object once it cannot get there; see
    /// `MemoryTrap`). Excludes `--expert-grasp-offset`.
    #[arg(long, conflicts_with = "expert_grasp_offset")]
    pub expert_memory_trap: Option<u64>,
    /// Scripted expert only: grasp attempts per pick before it gives the pick up (default 3, the nominal
    /// expert's). The memory-trap control spends its first attempts at the memorised point, and the chain
    /// makes a zone only after the second failure there, so with 3 only one attempt is left for the object.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=100))]
    pub expert_max_attempts: Option<u16>,
}

/// A policy made from [`PolicyArgs`].
pub struct Built {
    /// The policy.
    pub policy: Box<dyn Policy>,
    /// The image size its cameras must render at (BcPolicy's), when it has one.
    pub image_size: Option<u32>,
}

fn cfg(field: &str, reason: impl Into<String>) -> EvalError {
    EvalError::Config {
        field: field.into(),
        reason: reason.into(),
    }
}

impl PolicyArgs {
    /// `kind` with every other flag at its command-line default.
    pub fn new(kind: PolicyKind) -> Self {
        Self {
            policy: kind,
            weights: None,
            url: None,
            timeout: None,
            retries: None,
            image_size: REMOTE_IMAGE_SIZE,
            remote_config: None,
            secret_file: None,
            expert_grasp_offset: None,
            expert_memory_trap: None,
            expert_max_attempts: None,
        }
    }

    /// The scripted expert's config from the `--expert-*` flags.
    ///
    /// # Errors
    /// [`EvalError::Config`] naming the flag: a grasp offset that is not 3 finite numbers, or both faults.
    pub fn expert_config(&self) -> Result<ExpertConfig, EvalError> {
        let mut c = ExpertConfig::default();
        if let Some(v) = &self.expert_grasp_offset {
            let [x, y, z] = v.as_slice() else {
                return Err(cfg(
                    "--expert-grasp-offset",
                    format!("expected dx,dy,dz (3 numbers), got {}", v.len()),
                ));
            };
            if !v.iter().all(|c| c.is_finite()) {
                return Err(cfg("--expert-grasp-offset", format!("{v:?} is not finite")));
            }
            c.fault = Some(ExpertFault::GraspOffset(Vector3::new(*x, *y, *z)));
        }
        if let Some(seed) = self.expert_memory_trap {
            if c.fault.is_some() {
                return Err(cfg(
                    "--expert-memory-trap",
                    "cannot be combined with --expert-grasp-offset",
                ));
            }
            c.fault = Some(ExpertFault::MemoryTrap(MemoryTrap {
                seed,
                ..MemoryTrap::default()
            }));
        }
        if let Some(n) = self.expert_max_attempts {
            c.max_attempts = usize::from(n);
        }
        Ok(c)
    }

    /// The weight file: `--weights`, else `default`.
    ///
    /// # Errors
    /// [`EvalError::Config`] when neither names one.
    pub fn weights_or(&self, default: Option<&Path>) -> Result<PathBuf, EvalError> {
        self.weights
            .clone()
            .or_else(|| default.map(Path::to_path_buf))
            .ok_or_else(|| cfg("--weights", "--policy bc needs a weight file"))
    }

    /// The remote client's options: `--remote-config` if given, then the flags.
    ///
    /// # Errors
    /// The file's read or parse error, or an invalid value.
    pub fn remote_config(&self) -> Result<RemoteVlaConfig, EvalError> {
        let mut c = match &self.remote_config {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| EvalError::Io {
                    path: p.clone(),
                    source,
                })?;
                toml::from_str(&text).map_err(|e| EvalError::Format {
                    path: p.clone(),
                    reason: e.to_string(),
                })?
            }
            None => RemoteVlaConfig::default(),
        };
        if let Some(url) = &self.url {
            c.url.clone_from(url);
        }
        if let Some(t) = self.timeout {
            c.timeout_s = t;
        }
        if let Some(r) = self.retries {
            c.max_retries = r;
        }
        if let Some(f) = &self.secret_file {
            c.secret_file = Some(f.clone());
        }
        c.validate()?;
        Ok(c)
    }

    /// Makes the policy. `hidden_layers`: the BcPolicy layers whose hidden states it returns (`None`: its
    /// default, all of them; `Some(vec![])`: none, e.g. under the oracle). `default_weights` is the command's
    /// own default weight file.
    ///
    /// # Errors
    /// A missing or malformed weight file, an invalid remote config or grasp offset.
    pub fn build(
        &self,
        default_weights: Option<&Path>,
        hidden_layers: Option<Vec<u32>>,
    ) -> Result<Built, EvalError> {
        Ok(match self.policy {
            PolicyKind::Bc => {
                let path = self.weights_or(default_weights)?;
                if !path.exists() {
                    return Err(cfg(
                        "--weights",
                        format!(
                            "{} does not exist (a clean checkout ships eval/weights/bc_spatial.safetensors)",
                            path.display()
                        ),
                    ));
                }
                crate::checksum::verify_or_warn(&path, "weight file")?;
                let (mut p, _) = BcPolicy::load(&path, tch::Device::Cpu)?;
                let size = p.config().image_size as u32;
                if let Some(layers) = hidden_layers {
                    p.set_hidden_layers(layers)?;
                }
                Built {
                    policy: Box::new(p),
                    image_size: Some(size),
                }
            }
            PolicyKind::Expert => {
                let c = self.expert_config()?;
                Built {
                    policy: Box::new(ScriptedExpert::new(c)),
                    image_size: None,
                }
            }
            PolicyKind::Remote => Built {
                policy: Box::new(RemoteVla::new(self.remote_config()?)?),
                // OpenVLA-OFT's LIBERO client renders at 256 (`env_img_res`); the server resizes.
                image_size: Some(self.image_size),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Regression: the flags' defaults overwrote a `--remote-config` file's url, timeout and retries.
    #[test]
    fn remote_config_file_values_survive_flags_left_out() {
        let dir = std::env::temp_dir().join(format!("probeact-build-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("remote.toml");
        std::fs::write(
            &file,
            "url = \"http://10.0.0.7:9000/act\"\ntimeout_s = 4.0\nmax_retries = 7\n",
        )
        .unwrap();
        let mut args = PolicyArgs::new(PolicyKind::Remote);
        args.remote_config = Some(file.clone());
        let c = args.remote_config().unwrap();
        assert_eq!(
            (c.url.as_str(), c.timeout_s, c.max_retries),
            ("http://10.0.0.7:9000/act", 4.0, 7)
        );
        args.retries = Some(0);
        assert_eq!(
            args.remote_config().unwrap().max_retries,
            0,
            "a given flag wins"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn expert_flags_reach_the_expert_config() {
        let mut args = PolicyArgs::new(PolicyKind::Expert);
        assert_eq!(
            args.expert_config().unwrap().max_attempts,
            ExpertConfig::default().max_attempts
        );
        args.expert_max_attempts = Some(5);
        args.expert_memory_trap = Some(1);
        let c = args.expert_config().unwrap();
        assert_eq!(c.max_attempts, 5);
        assert!(matches!(c.fault, Some(ExpertFault::MemoryTrap(t)) if t.seed == 1));
        args.expert_grasp_offset = Some(vec![0.06, 0.0]);
        assert!(args.expert_config().is_err(), "two numbers and two faults");
    }
}
