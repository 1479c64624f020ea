//! The BDDL parser (`probeact_sim_libero::Problem::parse`: s-expressions, then LIBERO's problem structure) on
//! arbitrary text: it must return `Ok` or `Err`, never panic, overflow or run away.
#![no_main]

use libfuzzer_sys::fuzz_target;
use probeact_sim_libero::Problem;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(p) = Problem::parse(text, "<fuzz>") {
            // The accessors scene composition calls next must not panic on whatever parsed.
            for atom in p.goal.iter().chain(&p.init) {
                let _ = atom.to_string();
            }
            let _ = p.placed_fixtures().count();
            for r in &p.regions {
                let _ = p.region(&r.key);
            }
        }
    }
});
