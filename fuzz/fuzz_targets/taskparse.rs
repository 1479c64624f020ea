//! `probeact_taskparse::parse` on arbitrary text: `Ok(plan)` within the documented step bound, or `Err`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(plan) = probeact_taskparse::parse(text) {
            assert!(plan.steps.len() <= probeact_taskparse::MAX_STEPS);
        }
    }
});
