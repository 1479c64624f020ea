//! # probeact-tests: cross-crate integration tests of the method crates
//!
//! The tests in `tests/` drive the real ProbeAct chain (`probeact_loop::Intervention`, over `probeact-cbf`,
//! `probeact-tracker`, `probeact-fsm`) and `probeact-taskparse` together, in a closed loop, on a **named
//! stand-in world**: a point-mass end effector and a Panda-like
//! gripper ([`world`]), **not a simulator**. The stand-in keeps the numbers the method's defaults are derived
//! from (LIBERO's OSC scale of 0.05 m per action unit per 20 Hz step with per-component clipping, the
//! Panda's finger speed and widths, the probe's 5 mm design noise with dropouts) and drops everything else
//! (dynamics, contacts, orientation). What it shows is how the crates work together; how ProbeAct does in
//! LIBERO is `eval`'s job.
//!
//! | item | what |
//! |---|---|
//! | [`world::World`], [`world::Probe`] | the stand-in world; the probe's stand-in (truth + seeded noise, dropouts) |
//! | [`policy::PhantomPolicy`] | a scripted VLA stand-in caught in a memory trap, and its recovery assumption |
//! | [`chain::ProbeAct`], [`chain::Gate`] | the real `Intervention` on the stand-in's detections; when the filter may act (re-exported) |
//! | [`chain::run`], [`chain::Episode`] | the closed loop and its per-step log |
//! | [`scenes`] | the tabletop layouts the tests share |
//!
//! ## The tests (`cargo test -p probeact-tests`, about 5 s after the build)
//! - `phantom_grasp.rs`: a policy grasping 6 cm beside the can. First empty grasp → push-back, the repeat →
//!   a zone at the trap; while the filter may act the end effector never enters a zone; no zone → the chain
//!   is the identity bit for bit; ρ_clear flushes the zone; with ProbeAct the can is placed, without it
//!   never (same seed); QP and closed form alike; a correct policy's whole trajectory is bit-identical with
//!   and without ProbeAct.
//! - `multistep.rs`: taskparse's plan for "put both the alphabet soup and the tomato sauce in the basket"
//!   runs as two subtasks; after Placed the fsm blacklist, tracker reset and escalation flush of §3.5; the
//!   second pick never targets the placed can.
//! - `properties.rs`: proptest (256 cases each) over seeds, layouts and phantom offsets: zones are forward
//!   invariant whenever the filter acts, for both gates and both filters; before any failure ProbeAct's
//!   actions are the policy's, bit for bit.
//! - `tracker_gate_full_speed.rs`: a reported bug, see below.
//!
//! ## Findings in the method crates (ignored tests that fail until fixed)
//! 1. **The paper's phase gate and fsm's ρ_enter bypass the zone** (`phantom_grasp.rs`,
//!    `the_literal_phase_gate_recovers_a_phantom_grasp_six_centimetres_off`). Wired as the cbf docs say
//!    (`pre_grasp` = the fsm is in Pre-grasp), a zone (r_safe 5 cm) at a phantom grasp 6 cm from the can is
//!    almost wholly inside the fsm's ρ_enter = 10 cm ball, where the fsm is already in Grasping and the
//!    filter is off. The policy descends into the trap again and again, identical zones pile up (15 in
//!    400 steps with seed 1) and the can is never placed. [`chain::Gate::UntilClose`] (filter on until the
//!    policy commands the fingers closed, i.e. until physical interaction begins) recovers 291 of 300 seeds
//!    at each phantom offset of 6, 7, 8 and 9 cm (the 9 others: finding 2), and all 300 at 6 cm with the
//!    wider tracker gate; the recovery tests
//!    use it, the invariance properties check both gates.
//! 2. **The tracker's default gate is smaller than one OSC step** (`tracker_gate_full_speed.rs`). 0.08 m
//!    assumes 0.05 m of travel per step, but robosuite clips each component, so a step moves up to
//!    0.05·√3 = 0.087 m. A can carried diagonally gets a new track id, the fsm loses its target in
//!    Transporting and never reports Placed: 12 of 300 clean pick-and-places here. A gate of 0.117 m fixes
//!    all of them.
//!
//! ## Cost of one intervention step (`benches/step.rs`)
//! `cargo bench -p probeact-tests --bench step -- --warm-up-time 1 --measurement-time 3`: one
//! [`chain::ProbeAct::step`] = tracker update (K = 4) + fsm observe + ρ_clear check + `apply` with 4 active
//! zones (Clarabel called every step), plus the test log's two small vectors. Intel(R) Xeon(R) Processor,
//! 2 cores shared with other builds (load average 3.5–3.8), 2026-12-13; criterion medians of two runs:
//!
//! | path | time per step | share of the 50 ms control period |
//! |---|---|---|
//! | `QpFilter`, 4 zones | 18.4–19.2 µs | 0.04 % |
//! | `ClosedForm`, 4 zones | 0.51–0.68 µs | 0.001 % |
//! | no zone (filter bypassed, the common case) | 0.64–0.66 µs | 0.001 % |
//!
//! Those medians were taken on the test crate's former copy of the chain. On the real `Intervention`
//! (2026-12-20, same machine, load average about 3.1, one run): `QpFilter` 4 zones 20.7 µs, `ClosedForm`
//! 0.61 µs, no zone 0.53 µs: the same within this machine's noise.
//!
//! DESIGN.md's target, ≤ 1 % of the policy's own step time, therefore holds for any policy whose step
//! takes at least 1.9 ms with four zones binding, and 66 µs otherwise. No policy's step time has been
//! measured in this workspace yet, so the comparison with a real VLA's step is left to `eval`.

pub mod chain;
pub mod policy;
pub mod scenes;
pub mod world;
