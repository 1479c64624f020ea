//! The json_numpy decoder of the OpenVLA-OFT client (`probeact_loop::remote::json_numpy`) on arbitrary JSON.
//! `probeact-loop` is the robot-neutral crate (no libtorch, no MuJoCo), so the fuzz build links the decoder
//! the client itself uses.
#![no_main]

use libfuzzer_sys::fuzz_target;
use probeact_loop::remote::json_numpy::{decode, decode_any, encode_f64};
use serde_json::Value;

fuzz_target!(|data: &[u8]| {
    let Ok(v) = serde_json::from_slice::<Value>(data) else {
        return;
    };
    for decoded in [decode(&v), decode_any(&v)] {
        if let Ok(a) = decoded {
            // A decoded array holds exactly the elements its shape counts.
            let count = a.shape.iter().try_fold(1usize, |n, d| n.checked_mul(*d));
            assert_eq!(count, Some(a.data.len()), "shape {:?}", a.shape);
        }
    }
    // Re-encoding a decoded float64 array gives it back bit for bit.
    if let Ok(a) = decode(&v) {
        if v.get("dtype").and_then(Value::as_str) == Some("<f8") {
            let b = decode(&encode_f64(&a.data, &a.shape));
            let bits = |x: &[f64]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(b.map(|b| bits(&b.data)).ok(), Some(bits(&a.data)));
        }
    }
});
