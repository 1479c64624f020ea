//! JSON config loading of the method crates: `serde_json::from_slice` then `validate()`, for `CbfConfig`,
//! `FsmConfig` and `TrackerConfig` (the first byte picks which). A config that validates must also survive
//! save → load → validate, as a run's recorded config is reloaded by `probeact` later.
#![no_main]

use libfuzzer_sys::fuzz_target;
use serde::{de::DeserializeOwned, Serialize};

fn check<C: DeserializeOwned + Serialize, E: std::fmt::Debug>(
    data: &[u8],
    validate: impl Fn(&C) -> Result<(), E>,
) {
    let Ok(c) = serde_json::from_slice::<C>(data) else {
        return;
    };
    if validate(&c).is_ok() {
        let text = serde_json::to_vec(&c).expect("a valid config serialises");
        let back: C = serde_json::from_slice(&text).expect("a saved valid config loads");
        if let Err(e) = validate(&back) {
            panic!("a valid config fails validation after a JSON round trip: {e:?}");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((which, json)) = data.split_first() else {
        return;
    };
    match which % 3 {
        0 => check(json, probeact_cbf::CbfConfig::validate),
        1 => check(json, probeact_fsm::FsmConfig::validate),
        _ => check(json, probeact_tracker::TrackerConfig::validate),
    }
});
