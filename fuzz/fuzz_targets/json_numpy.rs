//! The json_numpy decoder of the OpenVLA-OFT client (`eval/src/policy/remote/json_numpy.rs`) on arbitrary
//! JSON. The module is compiled here from that very file (it needs only base64 and serde_json), so the fuzz
//! build does not drag in libtorch and MuJoCo, and a fix there is a fix here.
#![no_main]

#[path = "../../eval/src/policy/remote/json_numpy.rs"]
#[allow(dead_code)]
mod json_numpy;

use libfuzzer_sys::fuzz_target;
use serde_json::Value;

fuzz_target!(|data: &[u8]| {
    let Ok(v) = serde_json::from_slice::<Value>(data) else {
        return;
    };
    for decoded in [json_numpy::decode(&v), json_numpy::decode_any(&v)] {
        if let Ok(a) = decoded {
            // A decoded array holds exactly the elements its shape counts.
            let count = a.shape.iter().try_fold(1usize, |n, d| n.checked_mul(*d));
            assert_eq!(count, Some(a.data.len()), "shape {:?}", a.shape);
        }
    }
    // Re-encoding a decoded float64 array gives it back bit for bit.
    if let Ok(a) = json_numpy::decode(&v) {
        if v.get("dtype").and_then(Value::as_str) == Some("<f8") {
            let b = json_numpy::decode(&json_numpy::encode_f64(&a.data, &a.shape));
            let bits = |x: &[f64]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(b.map(|b| bits(&b.data)).ok(), Some(bits(&a.data)));
        }
    }
});
