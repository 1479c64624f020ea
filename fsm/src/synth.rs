//! A small synthetic-trajectory generator: straight-line end-effector moves, Panda-speed fingers, objects
//! that ride along when attached and fall under gravity when let go; optional Gaussian noise.
//!
//! The scenes of the crate's tests and of its benchmark (a bowl, a plate and a ramekin on a LIBERO-like
//! table) are built here, so that `tests/` and `benches/` share one generator without including a file by
//! path. It is an ordinary public module rather than one behind a feature: it is plain Rust over `nalgebra`
//! (already a dependency), costs nothing at run time, and other crates may drive a [`Detector`] with the
//! same scenes.
//! It models nothing beyond what the machine reads, and is not part of the method.

use nalgebra::{Point3, Vector3};

use crate::{Detector, Event, KinematicFsm, KinematicObs, ObjectObs};

/// Finger travel per control step: a full 0.08 m stroke takes 8 actions in robosuite 1.4.
pub const FINGER_STEP: f64 = 0.01;
/// Control period, seconds (LIBERO runs at 20 Hz).
pub const DT: f64 = 0.05;
/// Gripper width fully open, metres.
pub const OPEN: f64 = 0.08;
/// Width with the fingertip pads touching (nothing between them).
pub const CLOSED_ON_NOTHING: f64 = 0.001;

/// The noise the defaults are designed for (per axis, per frame, σ in metres).
#[derive(Debug, Clone, Copy)]
pub struct Noise {
    /// End-effector position, per axis.
    pub ee: f64,
    /// Gripper width.
    pub q: f64,
    /// Object positions and the placement target, per axis.
    pub obj: f64,
}

/// The design noise: 0.5 mm on the end-effector, 0.1 mm on the gripper width, 5 mm on objects.
pub const DESIGN_NOISE: Noise = Noise {
    ee: 0.0005,
    q: 0.0001,
    obj: 0.005,
};

/// One generated control step.
#[derive(Debug, Clone)]
pub struct Frame {
    /// End-effector position.
    pub ee: Point3<f64>,
    /// Gripper width.
    pub q: f64,
    /// Every object's position.
    pub objects: Vec<ObjectObs>,
    /// The placement target the machine is told, if any.
    pub target: Option<Point3<f64>>,
}

impl Frame {
    /// The frame as the machine reads it.
    pub fn obs(&self) -> KinematicObs<'_> {
        KinematicObs {
            ee: self.ee,
            gripper_width: self.q,
            objects: &self.objects,
            place_target: self.target,
        }
    }
}

#[derive(Debug, Clone)]
struct Obj {
    id: u64,
    pos: Point3<f64>,
    held: Option<Vector3<f64>>,
    /// Resting height and vertical speed while falling.
    falling: Option<(f64, f64)>,
}

/// Builds a trajectory step by step.
#[derive(Debug, Clone)]
pub struct Script {
    ee: Point3<f64>,
    q: f64,
    q_goal: f64,
    objects: Vec<Obj>,
    target: Option<Point3<f64>>,
    frames: Vec<Frame>,
}

/// Shorthand for `Point3::new(x, y, z)`.
pub fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

impl Script {
    /// An empty script with the end-effector at `ee` and the fingers open.
    pub fn new(ee: Point3<f64>) -> Self {
        Self {
            ee,
            q: OPEN,
            q_goal: OPEN,
            objects: Vec::new(),
            target: None,
            frames: Vec::new(),
        }
    }

    /// Adds object `id` resting at `pos`.
    pub fn object(mut self, id: u64, pos: Point3<f64>) -> Self {
        self.objects.push(Obj {
            id,
            pos,
            held: None,
            falling: None,
        });
        self
    }

    /// The placement target every frame reports.
    pub fn place_target(mut self, t: Option<Point3<f64>>) -> Self {
        self.target = t;
        self
    }

    /// Straight line to `to` in `steps` frames; the fingers keep moving toward their goal meanwhile.
    pub fn move_to(&mut self, to: Point3<f64>, steps: usize) -> &mut Self {
        let from = self.ee;
        for k in 1..=steps {
            self.ee = from + (to - from) * (k as f64 / steps as f64);
            self.tick();
        }
        self
    }

    /// `steps` frames with the arm still.
    pub fn wait(&mut self, steps: usize) -> &mut Self {
        for _ in 0..steps {
            self.tick();
        }
        self
    }

    /// Sets the finger goal; it is reached at FINGER_STEP per frame during later moves or waits.
    pub fn fingers(&mut self, goal: f64) -> &mut Self {
        self.q_goal = goal;
        self
    }

    /// Moves the fingers to `goal` with the arm still.
    pub fn gripper_to(&mut self, goal: f64) -> &mut Self {
        self.q_goal = goal;
        while (self.q - goal).abs() > 1e-12 {
            self.tick();
        }
        self
    }

    /// The object now rides with the end-effector at its current offset.
    pub fn attach(&mut self, id: u64) -> &mut Self {
        let ee = self.ee;
        for o in self.objects.iter_mut().filter(|o| o.id == id) {
            o.held = Some(o.pos - ee);
        }
        self
    }

    /// The object is let go and falls to `rest_z`.
    pub fn detach(&mut self, id: u64, rest_z: f64) -> &mut Self {
        for o in self.objects.iter_mut().filter(|o| o.id == id) {
            o.held = None;
            o.falling = Some((rest_z, 0.0));
        }
        self
    }

    fn tick(&mut self) {
        let dq = (self.q_goal - self.q).clamp(-FINGER_STEP, FINGER_STEP);
        self.q += dq;
        for o in &mut self.objects {
            if let Some(off) = o.held {
                o.pos = self.ee + off;
            } else if let Some((rest, vz)) = o.falling {
                let vz = vz + 9.81 * DT;
                o.pos.z = (o.pos.z - vz * DT).max(rest);
                o.falling = (o.pos.z > rest).then_some((rest, vz));
            }
        }
        self.frames.push(Frame {
            ee: self.ee,
            q: self.q,
            objects: self
                .objects
                .iter()
                .map(|o| ObjectObs {
                    id: o.id,
                    position: o.pos,
                })
                .collect(),
            target: self.target,
        });
    }

    /// The frames generated so far, noise-free.
    pub fn frames(&self) -> Vec<Frame> {
        self.frames.clone()
    }

    /// The same frames with independent Gaussian noise on every signal (the placement target too, since
    /// in practice it is probed as well).
    pub fn noisy(&self, noise: Noise, seed: u64) -> Vec<Frame> {
        let mut rng = Gauss::new(seed);
        self.frames
            .iter()
            .map(|f| Frame {
                ee: f.ee + rng.vec(noise.ee),
                q: f.q + rng.sample() * noise.q,
                objects: f
                    .objects
                    .iter()
                    .map(|o| ObjectObs {
                        id: o.id,
                        position: o.position + rng.vec(noise.obj),
                    })
                    .collect(),
                target: f.target.map(|t| t + rng.vec(noise.obj)),
            })
            .collect()
    }
}

/// Deterministic standard normal samples (splitmix64 + Box–Muller), so tests need no RNG crate.
pub struct Gauss {
    state: u64,
}

impl Gauss {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// The next standard normal sample.
    pub fn sample(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// Three independent samples scaled by `sigma`.
    pub fn vec(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.sample(), self.sample(), self.sample()) * sigma
    }
}

/// Replays recorded frames, one row per control step: end-effector xyz, gripper width, then two objects'
/// xyz (ids 0 and 1), metres, as the regression tests hold them; returns (step, event) pairs, the first row
/// being step `first_step`.
pub fn replay(
    fsm: &mut KinematicFsm,
    rows: &[[f64; 10]],
    first_step: usize,
) -> Vec<(usize, Event)> {
    let mut events = Vec::new();
    for (i, f) in rows.iter().enumerate() {
        let objects = [
            ObjectObs {
                id: 0,
                position: Point3::new(f[4], f[5], f[6]),
            },
            ObjectObs {
                id: 1,
                position: Point3::new(f[7], f[8], f[9]),
            },
        ];
        let obs = KinematicObs {
            ee: Point3::new(f[0], f[1], f[2]),
            gripper_width: f[3],
            objects: &objects,
            place_target: None,
        };
        if let Some(e) = fsm.observe(&obs) {
            events.push((first_step + i, e));
        }
    }
    events
}

/// Runs a fresh default machine over the frames; returns (frame index, event) pairs.
pub fn run(frames: &[Frame]) -> Vec<(usize, Event)> {
    let mut fsm = KinematicFsm::default();
    run_with(&mut fsm, frames)
}

/// Runs `fsm` over the frames from its current state; returns (frame index, event) pairs.
pub fn run_with(fsm: &mut KinematicFsm, frames: &[Frame]) -> Vec<(usize, Event)> {
    frames
        .iter()
        .enumerate()
        .filter_map(|(i, f)| fsm.observe(&f.obs()).map(|e| (i, e)))
        .collect()
}

// ---- The scenes. A LIBERO-like table at z = 0.90: a bowl (id 1), a plate (id 2, the placement target) and
// a ramekin (id 3) off to the side. Grasps hold the bowl 3 cm below the grip site (a rim grasp).

/// The bowl's id: the object every grasp scene goes for.
pub const BOWL: u64 = 1;
/// The plate's id.
pub const PLATE: u64 = 2;
/// The ramekin's id.
pub const RAMEKIN: u64 = 3;
/// Where the bowl starts.
pub const BOWL_AT: Point3<f64> = Point3::new(0.0, 0.0, 0.90);
/// Where the plate is: the placement target.
pub const PLATE_AT: Point3<f64> = Point3::new(0.25, 0.12, 0.90);
/// Where a phantom grasp closes: 6 cm beside the bowl, inside ρ_enter.
pub const PHANTOM: Point3<f64> = Point3::new(0.06, 0.0, 0.93);

fn scene(target: Option<Point3<f64>>) -> Script {
    Script::new(p(-0.25, 0.0, 1.15))
        .object(BOWL, BOWL_AT)
        .object(PLATE, PLATE_AT)
        .object(RAMEKIN, p(-0.10, 0.22, 0.90))
        .place_target(target)
}

/// Width of a grasp across the bowl's rim (2.6 mm wall + 1 mm pad offset, slightly squeezed).
pub const RIM_WIDTH: f64 = 0.0033;

/// Approach, descend, close on the bowl, lift: the common start of the grasp scenes.
fn grasp_and_lift(s: &mut Script) {
    grasp_and_lift_at_width(s, 0.03);
}

fn grasp_and_lift_at_width(s: &mut Script, width: f64) {
    s.move_to(p(0.0, 0.0, 1.05), 20)
        .move_to(p(0.0, 0.0, 0.93), 8);
    s.gripper_to(width)
        .attach(BOWL)
        .wait(2)
        .move_to(p(0.0, 0.0, 1.08), 10);
}

/// The clean pick-and-place, holding the bowl by its rim: the thinnest grasp, just above ε_limit.
pub fn rim_pick_and_place() -> Script {
    let mut s = scene(Some(PLATE_AT));
    grasp_and_lift_at_width(&mut s, RIM_WIDTH);
    s.move_to(p(0.25, 0.12, 1.08), 20)
        .move_to(p(0.25, 0.12, 0.96), 8);
    s.detach(BOWL, 0.91)
        .gripper_to(OPEN)
        .move_to(p(0.25, 0.12, 1.12), 12);
    s
}

/// Clean pick-and-place onto the plate; `target` is what the caller tells the machine.
pub fn pick_and_place(target: Option<Point3<f64>>) -> Script {
    let mut s = scene(target);
    grasp_and_lift(&mut s);
    s.move_to(p(0.25, 0.12, 1.08), 20)
        .move_to(p(0.25, 0.12, 0.96), 8);
    // Let go 2 cm above the plate's top: the bowl settles onto it while the fingers open.
    s.detach(BOWL, 0.91)
        .gripper_to(OPEN)
        .move_to(p(0.25, 0.12, 1.12), 12);
    s
}

/// The pick-and-place with `extra` more objects in a row away from the path (for the bench).
pub fn pick_and_place_with_clutter(total: usize) -> Script {
    let mut s = scene(Some(PLATE_AT));
    for i in 0..total.saturating_sub(3) {
        s = s.object(10 + i as u64, p(-0.3 + 0.12 * i as f64, -0.3, 0.90));
    }
    grasp_and_lift(&mut s);
    s.move_to(p(0.25, 0.12, 1.08), 20)
        .move_to(p(0.25, 0.12, 0.96), 8);
    s.detach(BOWL, 0.91)
        .gripper_to(OPEN)
        .move_to(p(0.25, 0.12, 1.12), 12);
    s
}

/// Hard empty grasp: the fingers close fully beside the bowl, then the arm lifts.
pub fn hard_empty() -> Script {
    let mut s = scene(Some(PLATE_AT));
    s.move_to(PHANTOM + Vector3::new(0.0, 0.0, 0.12), 20)
        .move_to(PHANTOM, 8);
    s.gripper_to(CLOSED_ON_NOTHING)
        .move_to(PHANTOM + Vector3::new(0.0, 0.0, 0.17), 10);
    s
}

/// Soft empty grasp: the fingers stop on something 2 cm wide (not the bowl), the arm lifts, the bowl stays.
pub fn soft_empty(lift_steps: usize) -> Script {
    let mut s = scene(Some(PLATE_AT));
    s.move_to(PHANTOM + Vector3::new(0.0, 0.0, 0.12), 20)
        .move_to(PHANTOM, 8);
    s.gripper_to(0.02)
        .move_to(PHANTOM + Vector3::new(0.0, 0.0, 0.17), lift_steps)
        .wait(5);
    s
}

/// Soft empty grasp with slipping fingers: they stop at 3 cm beside the bowl, then keep closing by 3 mm a
/// frame while the arm rises 2 cm a frame (whatever they pinched sliding out), to 6 mm, above ε_limit; the
/// bowl stays. The grip never settles while the hand rises: the case
/// [`FsmConfig::soft_requires_unsettled_grip`](crate::FsmConfig::soft_requires_unsettled_grip) still reports.
pub fn slipping_soft_empty() -> Script {
    let mut s = scene(Some(PLATE_AT));
    s.move_to(PHANTOM + Vector3::new(0.0, 0.0, 0.12), 20)
        .move_to(PHANTOM, 8);
    s.gripper_to(0.03);
    for k in 1..=8 {
        let k = f64::from(k);
        s.fingers(0.03 - 0.003 * k)
            .move_to(PHANTOM + Vector3::new(0.0, 0.0, 0.02 * k), 1);
    }
    s.move_to(PHANTOM + Vector3::new(0.0, 0.0, 0.17), 10)
        .wait(5);
    s
}

/// The hand rises `rise` metres while the fingers close to `width`, then lifts 15 cm. `holds`: it closed on
/// the bowl, which comes along once the fingers have stopped (a real grasp, lifted at 6 mm per frame as the
/// expert lifts a rim grasp in LIBERO); otherwise it closed at
/// [`PHANTOM`] beside the bowl, which stays (a soft empty grasp when `width` > ε_limit). The scene of
/// [`FsmConfig::lift_from_closed`](crate::FsmConfig::lift_from_closed).
pub fn rise_while_closing(rise: f64, width: f64, holds: bool) -> Script {
    let mut s = scene(Some(PLATE_AT));
    let at = if holds { p(0.0, 0.0, 0.93) } else { PHANTOM };
    s.move_to(at + Vector3::new(0.0, 0.0, 0.12), 20)
        .move_to(at, 8);
    // The fingers start on the bottom frame; the hand rises from the next one while they close.
    s.fingers(width)
        .wait(1)
        .move_to(at + Vector3::new(0.0, 0.0, rise), 7)
        .gripper_to(width);
    if holds {
        s.attach(BOWL).wait(2);
    }
    s.move_to(at + Vector3::new(0.0, 0.0, rise + 0.15), 25)
        .wait(5);
    s
}

/// Where the bowl slips in [`mid_transport_drop`].
pub const SLIP_AT: Point3<f64> = Point3::new(0.12, 0.06, 1.08);

/// Mid-transport drop: halfway to the plate the bowl slips out and the fingers close on nothing.
pub fn mid_transport_drop() -> Script {
    let mut s = scene(Some(PLATE_AT));
    grasp_and_lift(&mut s);
    s.move_to(SLIP_AT, 10);
    s.detach(BOWL, 0.90)
        .fingers(CLOSED_ON_NOTHING)
        .move_to(p(0.25, 0.12, 1.08), 10);
    s
}

/// Where the gripper opens in [`premature_release`]: 0.17 m short of the plate.
pub const RELEASE_AT: Point3<f64> = Point3::new(0.10, 0.05, 1.08);

/// Premature release: the arm stops short of the plate, opens, and retreats.
pub fn premature_release(target: Option<Point3<f64>>) -> Script {
    let mut s = scene(target);
    grasp_and_lift(&mut s);
    s.move_to(RELEASE_AT, 10);
    s.detach(BOWL, 0.90)
        .gripper_to(OPEN)
        .move_to(RELEASE_AT + Vector3::new(0.0, 0.0, 0.08), 10)
        .wait(5);
    s
}

/// Nothing happens that deserves an event: the arm hovers over the bowl, descends, closes on it, holds still
/// without lifting, opens, and rises a little.
pub fn hover_close_hold_open() -> Script {
    let mut s = scene(Some(PLATE_AT));
    s.move_to(p(0.0, 0.0, 0.98), 20)
        .wait(20)
        .move_to(p(0.0, 0.0, 0.93), 6);
    s.gripper_to(0.03)
        .wait(30)
        .gripper_to(OPEN)
        .move_to(p(0.0, 0.0, 0.98), 6)
        .wait(20);
    s
}

/// The events' kinds, for compact assertions.
pub fn kinds(events: &[(usize, Event)]) -> Vec<&'static str> {
    events
        .iter()
        .map(|(_, e)| match e {
            Event::GraspConfirmed { .. } => "GraspConfirmed",
            Event::HardEmptyGrasp { .. } => "HardEmptyGrasp",
            Event::SoftEmptyGrasp { .. } => "SoftEmptyGrasp",
            Event::Drop { .. } => "Drop",
            Event::Placed { .. } => "Placed",
        })
        .collect()
}
