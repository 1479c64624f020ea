//! The first line of every results file: which manifest ran, and a [`Fingerprint`] of everything that decides
//! an episode's outcome, so a resumed, merged or reported file is known to hold records of one run.
//!
//! `eval` resumes a file only when the fingerprint equals its own ([`Fingerprint::diff`] names what differs
//! otherwise), `merge` and `report` combine only files whose fingerprints agree, and the code's version is kept
//! beside the fingerprint: a change there is a warning, not a refusal (a bug fix must not orphan a long run).

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::record::{Arm, PerceptionSource};
use crate::intervention::InterventionConfig;

/// The header's format marker and version: the key that tells a results header from anything else.
pub const RESULTS_FORMAT: u32 = 1;

/// The policy as the fingerprint sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyPrint {
    /// `bc`, `expert` or `remote`.
    pub kind: String,
    /// BcPolicy: sha256 of the weight file.
    pub weights_sha256: Option<String>,
    /// Remote: the server's URL (what answers there is not visible to the client; the URL is).
    pub url: Option<String>,
    /// The camera resolution rendered for the policy, pixels (`None`: no cameras).
    pub image_size: Option<u32>,
    /// Scripted expert: the deliberate grasp offset, metres.
    pub expert_grasp_offset: Option<Vec<f64>>,
    /// Scripted expert: the memory-trap fault's seed (absent in files written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert_memory_trap: Option<u64>,
    /// Scripted expert: attempts per pick, when not the default 3 (absent in files written before it
    /// existed, and whenever the default ran).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert_max_attempts: Option<u16>,
}

/// The protocol of an episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolPrint {
    /// Actions executed per policy query (`None`: the policy's whole chunk).
    pub actions_per_query: Option<usize>,
    /// No-op actions before the first query (OpenVLA-OFT's `num_steps_wait`).
    pub wait_actions: usize,
    /// Policy actions per episode (`None`: the suite's OpenVLA-OFT limit).
    pub max_steps: Option<usize>,
    /// Whether the ρ_clear flush uses the simulator's true target (the paper's §3.4).
    pub privileged_flush_target: bool,
    /// LIBERO-plus variants: the instruction form the policy got (absent for other manifests).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub liberoplus_instruction: Option<probeact_sim_libero::env::Instruction>,
}

/// Everything that decides an episode's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fingerprint {
    /// sha256 of the manifest file.
    pub manifest_sha256: String,
    /// The policy.
    pub policy: PolicyPrint,
    /// sha256 of the probe file (`None` under the oracle).
    pub probe_sha256: Option<String>,
    /// The hidden-state layer the probe reads.
    pub probe_layer: Option<usize>,
    /// The chain's perception.
    pub perception: PerceptionSource,
    /// Oracle perception: σ per axis, metres, of the noise on the true positions (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oracle_noise_m: Option<f64>,
    /// The intervention config, every key.
    pub intervention: Value,
    /// The episode protocol.
    pub protocol: ProtocolPrint,
    /// The arms this file holds.
    pub arms: Vec<Arm>,
    /// How images were rendered: `none` (no cameras), else `egl/<vendor>/<preset>`.
    pub renderer: String,
    /// MuJoCo's version string.
    pub mujoco: String,
    /// The libtorch version built against.
    pub libtorch: String,
}

/// The fingerprint field that may differ between the files of one run split over two machines, with
/// `--mixed-renderers`.
pub const RENDERER_FIELD: &str = "renderer";

/// The fingerprint field that may differ between runs of separate arms of one experiment (a baseline run and
/// a ProbeAct run of the same manifest), with `merge --separate-arms`.
pub const ARMS_FIELD: &str = "arms";

impl Fingerprint {
    /// Each field where `self` (the file's) and `ours` differ, as `path: theirs → ours` (nested fields
    /// dotted: `intervention.fsm.rho_enter: 0.1 → 0.08`), skipping the fields named in `allowed`.
    pub fn diff(&self, ours: &Fingerprint, allowed: &[&str]) -> Vec<String> {
        let (mut a, mut b) = (
            serde_json::to_value(self).unwrap_or(Value::Null),
            serde_json::to_value(ours).unwrap_or(Value::Null),
        );
        // A config key added since a file was written is absent from its header and takes its default, as
        // it would loading that config: compare the configs as loaded, not as written.
        for v in [&mut a, &mut b] {
            if let Some(c) = v.get_mut("intervention") {
                if let Ok(loaded) = serde_json::from_value::<InterventionConfig>(c.clone()) {
                    *c = serde_json::to_value(loaded).unwrap_or(Value::Null);
                }
            }
        }
        let mut out = Vec::new();
        diff_values("", &a, &b, &mut out);
        out.retain(|d| !allowed.iter().any(|f| d.starts_with(&format!("{f}:"))));
        out
    }
}

fn show(v: &Value) -> String {
    let s = match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(16).collect::<String>())
    } else {
        s
    }
}

fn diff_values(path: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                diff_values(
                    &p,
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    out,
                );
            }
        }
        _ if a != b => out.push(format!("{path}: {} → {}", show(a), show(b))),
        _ => {}
    }
}

/// The first line of a results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResultsHeader {
    /// The format version ([`RESULTS_FORMAT`]); the key's presence marks the line as a header.
    pub probeact_results: u32,
    /// The manifest's path as given (for people; the identity is `fingerprint.manifest_sha256`).
    pub manifest: String,
    /// Everything that decides an outcome.
    pub fingerprint: Fingerprint,
    /// The code that wrote the file: `probeact-eval VERSION`.
    pub code: String,
    /// A merged file of a run split over renderers (`merge --mixed-renderers`): every renderer its records
    /// ran on (each record carries its own); empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub renderers: Vec<String>,
}

/// The code's version as headers record it.
pub fn code_version() -> String {
    format!("probeact-eval {}", env!("CARGO_PKG_VERSION"))
}

/// MuJoCo's version string.
pub fn mujoco_version() -> String {
    mujoco_rs::mujoco_version().to_string()
}

/// The libtorch version this binary was built against (`LIBTORCH/build-version` at build time).
pub fn libtorch_version() -> String {
    option_env!("PROBEACT_LIBTORCH_VERSION")
        .unwrap_or("unknown")
        .trim()
        .to_string()
}

/// The EGL vendor the renderer uses: the glvnd vendor file named by `__EGL_VENDOR_LIBRARY_FILENAMES`
/// (`10_nvidia.json` → `nvidia`, `50_mesa.json` → `mesa`), else `default` (glvnd's own choice).
pub fn egl_vendor() -> String {
    std::env::var("__EGL_VENDOR_LIBRARY_FILENAMES")
        .ok()
        .and_then(|v| vendor_of(&v))
        .unwrap_or_else(|| "default".into())
}

/// The vendor of the first glvnd file in a `__EGL_VENDOR_LIBRARY_FILENAMES` value.
fn vendor_of(var: &str) -> Option<String> {
    let first = var.split(':').next()?;
    let stem = std::path::Path::new(first).file_stem()?.to_string_lossy();
    let v = stem.trim_start_matches(|c: char| c.is_ascii_digit() || c == '_');
    (!v.is_empty()).then(|| v.to_string())
}

/// A fingerprint for tests (the scripted expert under the oracle).
#[cfg(test)]
pub(crate) fn sample_fingerprint() -> Fingerprint {
    Fingerprint {
        manifest_sha256: "m".into(),
        policy: PolicyPrint {
            kind: "expert".into(),
            weights_sha256: None,
            url: None,
            image_size: None,
            expert_grasp_offset: None,
            expert_memory_trap: None,
            expert_max_attempts: None,
        },
        probe_sha256: None,
        probe_layer: None,
        perception: PerceptionSource::Oracle,
        oracle_noise_m: None,
        intervention: serde_json::json!({"fsm": {"rho_enter": 0.1}, "r_safe": 0.05}),
        protocol: ProtocolPrint {
            actions_per_query: Some(1),
            wait_actions: 10,
            max_steps: Some(30),
            privileged_flush_target: true,
            liberoplus_instruction: None,
        },
        arms: vec![Arm::Baseline],
        renderer: "none".into(),
        mujoco: "3.17.0".into(),
        libtorch: "2.11.0".into(),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn diff_names_nested_fields_and_skips_the_allowed_ones() {
        let a = sample_fingerprint();
        let mut b = sample_fingerprint();
        assert!(a.diff(&b, &[]).is_empty());
        b.intervention["fsm"]["rho_enter"] = serde_json::json!(0.08);
        b.protocol.max_steps = None;
        b.renderer = "egl/nvidia/Robosuite".into();
        let d = a.diff(&b, &[RENDERER_FIELD]);
        assert_eq!(
            d,
            vec![
                "intervention.fsm.rho_enter: 0.1 → 0.08".to_string(),
                "protocol.max_steps: 30 → null".to_string()
            ]
        );
        assert_eq!(a.diff(&b, &[]).len(), 3);
    }

    /// Regression (the chain issue, 2026-12-21): a new config key (`fsm.soft_requires_unsettled_grip`)
    /// made every results file written before it "another run", so a long run could not be resumed.
    #[test]
    fn regression_a_config_key_added_since_a_file_was_written_compares_as_its_default() {
        let mut a = sample_fingerprint();
        a.intervention = serde_json::to_value(InterventionConfig::default()).unwrap();
        let mut b = a.clone();
        a.intervention["fsm"]
            .as_object_mut()
            .unwrap()
            .remove("soft_requires_unsettled_grip")
            .unwrap();
        assert!(a.diff(&b, &[]).is_empty(), "{:?}", a.diff(&b, &[]));
        b.intervention["fsm"]["soft_requires_unsettled_grip"] = serde_json::json!(true);
        assert_eq!(
            a.diff(&b, &[]),
            vec!["intervention.fsm.soft_requires_unsettled_grip: false → true".to_string()]
        );
    }

    #[test]
    fn the_egl_vendor_is_read_from_the_glvnd_file_name() {
        let parse = |v: &str| vendor_of(v).unwrap();
        assert_eq!(
            parse("/usr/share/glvnd/egl_vendor.d/10_nvidia.json"),
            "nvidia"
        );
        assert_eq!(parse("/x/50_mesa.json:/y/10_nvidia.json"), "mesa");
    }
}
