//! A policy on a made-up robot, wrapped in ProbeAct, with nothing but `probeact-loop` (no simulator, no
//! libtorch): `cargo run -p probeact-loop --example made_up_robot`.
//!
//! The robot is a point-mass gripper over a table with one cube. Its one camera is an 8 × 8 overhead image in
//! which the cube is the red pixel. The "VLA" sees the cube (its hidden state carries where it saw it, as a
//! real VLA's does) yet drives to a memorised spot 8 cm away and closes there: a phantom grasp. A probe reads
//! the hidden state; the chain tracks the cube, notices the empty grasps, pushes back after the first and puts
//! a CBF zone on the spot after the second. The policy keeps pulling towards the spot, so the filter bends
//! every approach off the zone's surface; this toy policy never goes for the cube itself (a real VLA, which
//! also reads its images, may), so the episode ends at the step limit. It prints what the chain did.

use nalgebra::{Point3, Vector3};
use probeact_loop::{
    cameras, from_config, Action, CameraImage, ChainRun, Environment, EpisodeConfig,
    InterventionConfig, Observation, Observer, Policy, PolicyError, PolicyOutput, StepView,
};
use probeact_probe::{Detection, HiddenState, Probe, ProbeError, TokenLayout};

/// Metres per pixel of the overhead camera, and its size.
const PIXEL: f64 = 0.05;
const SIDE: usize = 8;
const TABLE_Z: f64 = 0.0;

/// The made-up robot: end effector, gripper, one cube.
struct ToyRobot {
    ee: Point3<f64>,
    width: f64,
    cube: Point3<f64>,
    held: bool,
    proprio: [f64; 4],
    image: Vec<u8>,
}

impl ToyRobot {
    fn new() -> Self {
        let mut r = Self {
            ee: Point3::new(0.0, 0.0, 0.25),
            width: 0.08,
            cube: Point3::new(0.175, 0.125, TABLE_Z + 0.02),
            held: false,
            proprio: [0.0; 4],
            image: Vec::new(),
        };
        r.sense();
        r
    }

    /// Renders the overhead image and the proprioception (end effector, gripper width).
    fn sense(&mut self) {
        self.image = vec![40; SIDE * SIDE * 3];
        let (u, v) = (
            (self.cube.x / PIXEL).floor() as usize,
            (self.cube.y / PIXEL).floor() as usize,
        );
        if u < SIDE && v < SIDE {
            self.image[(v * SIDE + u) * 3] = 255;
        }
        self.proprio = [self.ee.x, self.ee.y, self.ee.z, self.width];
    }
}

/// The robot's own error type (a real one would report lost connections, limits, e-stops).
#[derive(Debug)]
struct RobotError(String);

impl std::fmt::Display for RobotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RobotError {}

impl Environment for ToyRobot {
    type Error = RobotError;

    fn observe(&self) -> Observation<'_> {
        Observation {
            images: vec![CameraImage {
                name: cameras::AGENTVIEW,
                width: SIDE,
                height: SIDE,
                rgb: &self.image,
            }],
            proprio: &self.proprio,
            ee: self.ee,
            gripper_width: self.width,
            instruction: "pick up the cube",
            step: 0,
        }
    }

    fn step(&mut self, a: &Action) -> Result<bool, RobotError> {
        if a.iter().any(|v| !v.is_finite()) {
            return Err(RobotError(format!("non-finite action {a:?}")));
        }
        let d = Vector3::new(a[0], a[1], a[2]).map(|v| v.clamp(-1.0, 1.0)) * 0.05;
        self.ee += d;
        self.ee.z = self.ee.z.max(TABLE_Z + 0.01);
        let closing = a[6] > 0.0;
        if closing {
            let between = (self.ee - self.cube).norm() < 0.02;
            self.held |= between;
            self.width = if self.held {
                0.04
            } else {
                (self.width - 0.02).max(0.0)
            };
        } else {
            self.held = false;
            self.width = (self.width + 0.02).min(0.08);
        }
        if self.held {
            self.cube = self.ee;
        }
        self.sense();
        Ok(self.held && self.cube.z > TABLE_Z + 0.15)
    }
}

/// The "VLA": finds the red pixel (its hidden state is where it saw the cube) and drives to a memorised spot.
struct PhantomVla {
    memorised: Point3<f64>,
    closed_for: usize,
}

impl Policy for PhantomVla {
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        let img = obs.require_image("PhantomVla", cameras::AGENTVIEW)?;
        let seen = img
            .rgb
            .chunks_exact(3)
            .position(|p| p[0] == 255)
            .map(|i| {
                let (u, v) = (i % img.width, i / img.width);
                [
                    (u as f64 + 0.5) * PIXEL,
                    (v as f64 + 0.5) * PIXEL,
                    TABLE_Z + 0.02,
                ]
            })
            .unwrap_or([0.0; 3]);
        let to = self.memorised - obs.ee;
        let mut a: Action = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
        if to.norm() < 0.015 || self.closed_for > 0 {
            // At the spot: close, hold 4 steps, then lift and go again.
            self.closed_for += 1;
            a[6] = 1.0;
            if self.closed_for > 4 {
                a[2] = 1.0;
                a[6] = -1.0;
                self.closed_for = if obs.ee.z > 0.2 { 0 } else { self.closed_for };
            }
        } else {
            let u = to / 0.05;
            a[..3].copy_from_slice(u.map(|v| v.clamp(-1.0, 1.0)).as_slice());
        }
        let hidden = HiddenState::new(
            1,
            3,
            seen.iter().map(|v| *v as f32).collect(),
            TokenLayout::default(),
        )?;
        Ok(PolicyOutput {
            actions: vec![a],
            hidden: vec![hidden],
        })
    }
}

/// Reads the object position the policy's hidden state carries.
struct ReadOut;

impl Probe for ReadOut {
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        let d = h.data();
        Ok(vec![Detection {
            position: Point3::new(f64::from(d[0]), f64::from(d[1]), f64::from(d[2])),
            confidence: 1.0,
        }])
    }
}

/// Prints the chain's events and counts what it did.
#[derive(Default)]
struct Report {
    changed: usize,
    max_correction: f64,
}

impl<E> Observer<E> for Report {
    fn on_step(&mut self, _env: &mut E, v: &StepView<'_>) -> Result<(), probeact_loop::BoxError> {
        if let Some(r) = v.record {
            if let Some(e) = &r.event {
                println!("step {:3}: {e:?} (zones now {})", v.step, r.zones.len());
            }
            if r.correction > 0.0 {
                self.changed += 1;
                self.max_correction = self.max_correction.max(r.correction);
            }
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut robot = ToyRobot::new();
    let mut policy = PhantomVla {
        memorised: Point3::new(0.175 + 0.08, 0.125, TABLE_Z + 0.02),
        closed_for: 0,
    };
    let mut chain = from_config(ReadOut, &InterventionConfig::default(), 1)?;
    let config = EpisodeConfig {
        wait_actions: 0,
        max_steps: 200,
        ..EpisodeConfig::default()
    };
    let mut report = Report::default();
    let ep = probeact_loop::run_episode(
        &mut robot,
        &mut policy,
        Some(ChainRun {
            chain: &mut chain,
            execute: true,
        }),
        &config,
        &mut report,
    )
    .into_result()?;
    println!(
        "{} steps, success {}; the chain changed {} actions (largest correction {:.2} action units); \
         chain step {:.1} µs, policy query {:.1} µs",
        ep.steps, ep.success, report.changed, report.max_correction, ep.chain_us, ep.policy_us
    );
    Ok(())
}
