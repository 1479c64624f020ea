//! Decoding a deploy-server reply: the action chunk (checked for shape and finiteness, gripper post-processed)
//! and the optional hidden states of our wrapper's extension.

use super::{json_numpy, sign, snippet, RemoteVla};
use crate::error::{check_finite, LoopError};
use crate::policy::{Action, PolicyOutput};
use probeact_probe::{HiddenState, ImageTokens, TokenLayout};
use serde_json::{Map, Value};

impl RemoteVla {
    /// Decodes a reply body (the JSON text) into actions and hidden states, post-processing the gripper.
    pub fn parse_reply(&self, text: &str) -> Result<PolicyOutput, LoopError> {
        let url = &self.config.url;
        let proto = |field: &str, message: String| LoopError::Protocol {
            url: url.clone(),
            field: field.into(),
            message,
        };
        let mut v: Value =
            serde_json::from_str(text).map_err(|e| proto("$", not_json(text, &e)))?;
        // A double-encoding server sends the JSON text as a JSON string.
        if let Value::String(s) = &v {
            if s == "error" {
                return Err(LoopError::ServerError { url: url.clone() });
            }
            v = serde_json::from_str(s)
                .map_err(|e| proto("$", format!("a string holding {}", not_json(s, &e))))?;
            if v.as_str() == Some("error") {
                return Err(LoopError::ServerError { url: url.clone() });
            }
        }
        let (actions_v, extra) = match v {
            // A list of per-step arrays, or one chunk×7 json_numpy array.
            Value::Array(_) => (v, None),
            Value::Object(_) if json_numpy::is_array(&v) => (v, None),
            Value::Object(mut o) => {
                let a = o
                    .remove("actions")
                    .ok_or_else(|| proto("actions", "an object reply needs \"actions\"".into()))?;
                (a, Some(o))
            }
            ref other => {
                return Err(proto(
                    "$",
                    format!(
                        "expected a list of actions, got {}",
                        json_numpy::kind(other)
                    ),
                ))
            }
        };
        let mut actions = self.actions(&actions_v)?;
        if self.config.libero_gripper {
            for a in &mut actions {
                a[6] = -sign(2.0 * a[6] - 1.0);
            }
        }
        let hidden = match extra {
            Some(o) => self.hidden(&o)?,
            None => Vec::new(),
        };
        Ok(PolicyOutput { actions, hidden })
    }

    fn actions(&self, v: &Value) -> Result<Vec<Action>, LoopError> {
        let url = &self.config.url;
        let proto = |field: String, message: String| LoopError::Protocol {
            url: url.clone(),
            field,
            message,
        };
        // Either a list of per-step arrays (deploy.py) or one chunk×7 array.
        let rows: Vec<Vec<f64>> = match v.as_array() {
            Some(list) => list
                .iter()
                .enumerate()
                .map(|(i, a)| {
                    let arr = json_numpy::decode_any(a)
                        .map_err(|e| proto(format!("actions[{i}]"), e.0))?;
                    if arr.shape != [7] {
                        return Err(proto(
                            format!("actions[{i}]"),
                            format!("shape {:?}, expected [7]", arr.shape),
                        ));
                    }
                    Ok(arr.data)
                })
                .collect::<Result<_, _>>()?,
            None => {
                let arr = json_numpy::decode_any(v).map_err(|e| proto("actions".into(), e.0))?;
                if arr.shape.len() != 2 || arr.shape[1] != 7 {
                    return Err(proto(
                        "actions".into(),
                        format!("shape {:?}, expected [chunk, 7]", arr.shape),
                    ));
                }
                arr.data.chunks_exact(7).map(<[f64]>::to_vec).collect()
            }
        };
        if rows.is_empty() {
            return Err(proto("actions".into(), "empty chunk".into()));
        }
        if let Some(n) = self.config.chunk {
            if rows.len() != n {
                return Err(proto(
                    "actions".into(),
                    format!("{} actions, expected {n}", rows.len()),
                ));
            }
        }
        rows.iter()
            .enumerate()
            .map(|(i, r)| {
                check_finite(&format!("reply from {url}: actions[{i}]"), r)?;
                let mut a = [0.0; 7];
                a.copy_from_slice(r);
                Ok(a)
            })
            .collect()
    }

    fn hidden(&self, o: &Map<String, Value>) -> Result<Vec<HiddenState>, LoopError> {
        let url = &self.config.url;
        let proto = |field: String, message: String| LoopError::Protocol {
            url: url.clone(),
            field,
            message,
        };
        let Some(h) = o.get("hidden_states") else {
            return Ok(Vec::new());
        };
        let arrays: Vec<&Value> = match h.as_array() {
            // A plain nested list is one array; a list of json_numpy objects is one per layer.
            Some(list) if list.iter().all(json_numpy::is_array) => list.iter().collect(),
            _ => vec![h],
        };
        let layers: Vec<Option<u32>> = match o.get("hidden_layer") {
            None | Some(Value::Null) => vec![None; arrays.len()],
            Some(Value::Array(l)) => l
                .iter()
                .map(|x| x.as_u64().and_then(|x| u32::try_from(x).ok()))
                .collect(),
            Some(x) => vec![x.as_u64().and_then(|x| u32::try_from(x).ok())],
        };
        // Extension: a server whose hidden states are a whole token sequence (images, instruction, action
        // queries; `[tokens, dim]` arrays) says where the images and the instruction are, as a TokenLayout.
        let layout: Option<TokenLayout> = match o.get("hidden_layout") {
            None | Some(Value::Null) => None,
            Some(v) => Some(
                serde_json::from_value(v.clone())
                    .map_err(|e| proto("hidden_layout".into(), e.to_string()))?,
            ),
        };
        if layers.len() != arrays.len()
            || layers.iter().any(Option::is_none) && o.contains_key("hidden_layer")
        {
            return Err(proto(
                "hidden_layer".into(),
                format!("expected {} non-negative layer indices", arrays.len()),
            ));
        }
        arrays
            .iter()
            .zip(layers)
            .enumerate()
            .map(|(i, (a, layer))| {
                let field = format!("hidden_states[{i}]");
                let arr = json_numpy::decode_any(a).map_err(|e| proto(field.clone(), e.0))?;
                if let Some(layout) = &layout {
                    let [tokens, dim] = arr.shape[..] else {
                        return Err(proto(
                            format!("{field}.shape"),
                            format!("{:?}, expected [tokens, dim] with hidden_layout", arr.shape),
                        ));
                    };
                    check_finite(&format!("reply from {url}: {field}"), &arr.data)?;
                    let data = arr.data.iter().map(|x| *x as f32).collect();
                    let hs = HiddenState::new(tokens, dim, data, layout.clone())?;
                    return Ok(match layer {
                        Some(l) => hs.with_layer(l),
                        None => hs,
                    });
                }
                let (rows, cols, dim) = match arr.shape[..] {
                    [r, c, d] => (r, c, d),
                    [t, d] => {
                        let side = (t as f64).sqrt().round() as usize;
                        // Checked: with dim 0 the token count is unbounded by the data (t up to 2^64 − 1).
                        if side.checked_mul(side) != Some(t) {
                            return Err(proto(
                                format!("{field}.shape"),
                                format!("{t} tokens is not a square grid of patch tokens"),
                            ));
                        }
                        (side, side, d)
                    }
                    _ => {
                        return Err(proto(
                            format!("{field}.shape"),
                            format!(
                                "{:?}, expected [rows, cols, dim] or [tokens, dim]",
                                arr.shape
                            ),
                        ))
                    }
                };
                check_finite(&format!("reply from {url}: {field}"), &arr.data)?;
                let layout = TokenLayout {
                    images: vec![ImageTokens {
                        start: 0,
                        rows,
                        cols,
                    }],
                    language: None,
                };
                let data = arr.data.iter().map(|x| *x as f32).collect();
                let hs = HiddenState::new(rows * cols, dim, data, layout)?;
                Ok(match layer {
                    Some(l) => hs.with_layer(l),
                    None => hs,
                })
            })
            .collect()
    }
}

/// Why `text` is not JSON, naming the non-finite literal when that is the cause: Python's `json.dumps` writes
/// NaN and ±inf as the bare words `NaN`, `Infinity`, `-Infinity`, which JSON (and serde_json) rejects, so a
/// server that is not patched with json_numpy and produced NaN actions sends exactly this.
fn not_json(text: &str, e: &serde_json::Error) -> String {
    let at = text
        .lines()
        .nth(e.line().saturating_sub(1))
        .and_then(|line| {
            let from = e.column().saturating_sub(2);
            (from..from + 2).find_map(|i| line.get(i..))
        })
        .unwrap_or("");
    match ["-Infinity", "NaN", "Infinity"]
        .into_iter()
        .find(|w| at.starts_with(w) || at.get(1..).is_some_and(|r| r.starts_with(w)))
    {
        Some(w) => format!(
            "non-finite number `{w}` at line {} column {} (not JSON; Python writes NaN/inf so): {}",
            e.line(),
            e.column(),
            snippet(text)
        ),
        None => format!("not JSON ({e}): {}", snippet(text)),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::super::json_numpy::encode_f64;
    use super::super::RemoteVlaConfig;
    use super::*;
    use serde_json::json;

    fn reply_with_hidden(hidden: Value) -> Result<PolicyOutput, LoopError> {
        let vla = RemoteVla::new(RemoteVlaConfig::default()).unwrap();
        let actions: Vec<Value> = (0..8).map(|_| encode_f64(&[0.0; 7], &[7])).collect();
        vla.parse_reply(&json!({"actions": actions, "hidden_states": hidden}).to_string())
    }

    /// Regression: `[tokens, 0]` with tokens near 2^64 passed the byte-count check (0 elements) and then
    /// overflowed `side * side`.
    #[test]
    fn empty_hidden_states_with_huge_token_counts_are_errors() {
        for shape in [
            json!([u64::MAX, 0]),
            json!([1u64 << 40, 0]),
            json!([0, 0, 0]),
        ] {
            let h = json!({"__numpy__": "", "dtype": "<f4", "shape": shape});
            assert!(reply_with_hidden(h).is_err());
        }
    }

    #[test]
    fn non_json_names_the_literal_or_the_parser_error() {
        let vla = RemoteVla::new(RemoteVlaConfig::default()).unwrap();
        let msg = |t: &str| vla.parse_reply(t).unwrap_err().to_string();
        assert!(msg("[[1.0, NaN]]").contains("non-finite number `NaN` at line 1 column 8"));
        assert!(msg("[\n [-Infinity]]").contains("`-Infinity` at line 2"));
        assert!(msg("[1.0, Nope]").contains("not JSON (expected value"));
        assert!(msg("").contains("not JSON (EOF"));
    }
}
