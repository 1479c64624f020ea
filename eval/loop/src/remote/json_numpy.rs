//! The `json_numpy` encoding of numpy arrays that OpenVLA-OFT's deploy server speaks
//! (`json_numpy.patch()` in `vla-scripts/deploy.py`): an array is the object
//! `{"__numpy__": base64 of the raw C-order bytes, "dtype": numpy's dtype descriptor, "shape": [...]}`.
//!
//! Only the dtypes the protocol uses are supported: `|u1` (images), `<f4` and `<f8` (state, actions, hidden
//! states). Decoding checks that the byte count matches the shape.

use base64::engine::general_purpose::STANDARD;
use base64::Engine;
use serde_json::{json, Value};

/// Key of the base64 payload.
pub const NUMPY_KEY: &str = "__numpy__";

/// An array decoded from (or to be encoded as) `json_numpy`.
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    /// Dimensions, outermost first.
    pub shape: Vec<usize>,
    /// Values in C order, widened to f64 (u8 and f32 are exact in f64).
    pub data: Vec<f64>,
}

/// Why a value is not a `json_numpy` array (the caller adds where).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError(pub String);

/// Encodes `bytes` (uint8, C order) of `shape` as `json_numpy`.
pub fn encode_u8(bytes: &[u8], shape: &[usize]) -> Value {
    json!({ NUMPY_KEY: STANDARD.encode(bytes), "dtype": "|u1", "shape": shape })
}

/// Encodes `values` as little-endian float64 (`<f8`) of `shape`.
pub fn encode_f64(values: &[f64], shape: &[usize]) -> Value {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    json!({ NUMPY_KEY: STANDARD.encode(bytes), "dtype": "<f8", "shape": shape })
}

/// Encodes `values` as little-endian float32 (`<f4`) of `shape`.
pub fn encode_f32(values: &[f32], shape: &[usize]) -> Value {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    json!({ NUMPY_KEY: STANDARD.encode(bytes), "dtype": "<f4", "shape": shape })
}

/// Whether `v` looks like a `json_numpy` array (an object with the `__numpy__` key).
pub fn is_array(v: &Value) -> bool {
    v.get(NUMPY_KEY).is_some()
}

/// Decodes a `json_numpy` object.
pub fn decode(v: &Value) -> Result<NdArray, DecodeError> {
    let err = |m: String| DecodeError(m);
    let b64 = v
        .get(NUMPY_KEY)
        .and_then(Value::as_str)
        .ok_or_else(|| err(format!("expected a string under \"{NUMPY_KEY}\"")))?;
    let dtype = v
        .get("dtype")
        .and_then(Value::as_str)
        .ok_or_else(|| err("missing string \"dtype\"".into()))?;
    let shape = v
        .get("shape")
        .and_then(Value::as_array)
        .ok_or_else(|| err("missing list \"shape\"".into()))?
        .iter()
        .map(|d| {
            d.as_u64()
                .and_then(|d| usize::try_from(d).ok())
                .ok_or_else(|| err(format!("shape entry {d} is not a non-negative integer")))
        })
        .collect::<Result<Vec<usize>, _>>()?;
    let bytes = STANDARD
        .decode(b64)
        .map_err(|e| err(format!("invalid base64: {e}")))?;
    let count = shape
        .iter()
        .try_fold(1usize, |a, d| a.checked_mul(*d))
        .ok_or_else(|| err(format!("shape {shape:?} overflows")))?;
    let width = match dtype {
        "|u1" | "<u1" | "u1" => 1,
        "<f4" => 4,
        "<f8" => 8,
        other => {
            return Err(err(format!(
                "unsupported dtype {other:?} (expected |u1, <f4 or <f8)"
            )))
        }
    };
    // Checked: a shape such as [2^61] of <f8 would wrap to 0 bytes and let an empty payload through.
    let expected = count
        .checked_mul(width)
        .ok_or_else(|| err(format!("shape {shape:?} of {dtype} overflows")))?;
    if bytes.len() != expected {
        return Err(err(format!(
            "{} bytes for shape {shape:?} of {dtype} (expected {expected})",
            bytes.len(),
        )));
    }
    let data = match width {
        1 => bytes.iter().map(|b| f64::from(*b)).collect(),
        4 => bytes
            .chunks_exact(4)
            .map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect(),
        _ => bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect(),
    };
    Ok(NdArray { shape, data })
}

/// Decodes either a `json_numpy` object or a plain (nested) JSON list of numbers, which a server not patched
/// with `json_numpy` sends.
pub fn decode_any(v: &Value) -> Result<NdArray, DecodeError> {
    if is_array(v) {
        return decode(v);
    }
    let mut shape = Vec::new();
    let mut cur = v;
    while let Some(a) = cur.as_array() {
        shape.push(a.len());
        match a.first() {
            Some(first) => cur = first,
            None => break,
        }
    }
    if shape.is_empty() {
        return match v.as_f64() {
            Some(x) => Ok(NdArray {
                shape,
                data: vec![x],
            }),
            None => Err(DecodeError(format!(
                "expected a json_numpy array or a list of numbers, got {}",
                kind(v)
            ))),
        };
    }
    let mut data = Vec::new();
    flatten(v, &shape, &mut data)?;
    Ok(NdArray { shape, data })
}

fn flatten(v: &Value, shape: &[usize], out: &mut Vec<f64>) -> Result<(), DecodeError> {
    match shape.split_first() {
        None => match v.as_f64() {
            Some(x) => {
                out.push(x);
                Ok(())
            }
            // serde_json reads NaN/Infinity as errors; a JSON null is what some encoders write for NaN.
            None => Err(DecodeError(format!("expected a number, got {}", kind(v)))),
        },
        Some((n, rest)) => {
            let a = v
                .as_array()
                .filter(|a| a.len() == *n)
                .ok_or_else(|| DecodeError(format!("ragged list: expected {n} entries")))?;
            a.iter().try_for_each(|x| flatten(x, rest, out))
        }
    }
}

/// A short name of a JSON value's kind, for messages.
pub fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_bytes() {
        // numpy: base64.b64encode(np.array([1.0, -2.5], '<f8').tobytes()) == b'AAAAAAAA8D8AAAAAAAAEwA=='
        let v = encode_f64(&[1.0, -2.5], &[2]);
        assert_eq!(v[NUMPY_KEY], "AAAAAAAA8D8AAAAAAAAEwA==");
        assert_eq!(v["dtype"], "<f8");
        let u = encode_u8(&[0, 255, 7], &[1, 1, 3]);
        assert_eq!(u[NUMPY_KEY], "AP8H");
        assert_eq!(decode(&u).unwrap().data, vec![0.0, 255.0, 7.0]);
    }

    #[test]
    fn rejects_wrong_byte_count_and_dtype() {
        let mut v = encode_f32(&[1.0, 2.0], &[2]);
        v["shape"] = json!([3]);
        assert!(decode(&v).unwrap_err().0.contains("expected 12"));
        v["dtype"] = json!("<i8");
        assert!(decode(&v).unwrap_err().0.contains("unsupported dtype"));
        assert!(decode(&json!({"__numpy__": "!!", "dtype": "<f4", "shape": [0]})).is_err());
    }

    /// Regression: `count * width` overflowed (a panic with overflow checks, a wrap to 0 bytes without).
    #[test]
    fn huge_shape_with_empty_payload_is_rejected() {
        for (dtype, n) in [
            ("<f8", 1u64 << 61),
            ("<f4", 1 << 62),
            ("<f8", u64::MAX / 4 + 1),
        ] {
            let v = json!({NUMPY_KEY: "", "dtype": dtype, "shape": [n]});
            let e = decode(&v).unwrap_err();
            assert!(e.0.contains("overflows"), "{}", e.0);
        }
    }

    #[test]
    fn plain_lists() {
        let a = decode_any(&json!([[1, 2], [3, 4.5]])).unwrap();
        assert_eq!(a.shape, vec![2, 2]);
        assert_eq!(a.data, vec![1.0, 2.0, 3.0, 4.5]);
        assert!(decode_any(&json!([[1, 2], [3]])).is_err());
        assert!(decode_any(&json!([1, null])).is_err());
        assert!(decode_any(&json!("x")).is_err());
    }

    proptest! {
        #[test]
        fn f32_f64_round_trip(v in proptest::collection::vec(-1e6f32..1e6, 0..40)) {
            let a = decode(&encode_f32(&v, &[v.len()])).unwrap();
            prop_assert_eq!(a.data, v.iter().map(|x| f64::from(*x)).collect::<Vec<_>>());
            let w: Vec<f64> = v.iter().map(|x| f64::from(*x) * 1.000_001).collect();
            let b = decode(&encode_f64(&w, &[1, w.len()])).unwrap();
            prop_assert_eq!(b.shape, vec![1, w.len()]);
            prop_assert_eq!(b.data, w);
        }
    }
}
