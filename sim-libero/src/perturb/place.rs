//! Placing the distractor on the table without collisions (parry3d), and the contact check the tests use.
//!
//! Shapes: every collidable geom (`contype | conaffinity ≠ 0`, planes aside) is its MuJoCo bounding box
//! (`geom_aabb`, in the geom frame) posed in the world, a parry `Cuboid`; boxes contain the geoms, so "boxes apart"
//! implies "geoms apart". A candidate pose (uniform x, y over the workspace regions' extent widened by
//! [`SPREAD`], uniform yaw) is kept when
//! 1. five downward rays (footprint centre and corners, MuJoCo `mj_ray`) all hit the support (the workspace body
//!    and its children; the world's own geoms on the floor arena) within [`FLAT`] of each other: the object stands
//!    on the table, not over an edge or on another object;
//! 2. the object, lifted [`CLEARANCE`] above the highest hit, keeps [`MARGIN`] from every other box (objects,
//!    fixtures, the robot) by parry's `distance`.
//!
//! Draws come from a ChaCha8 stream of the episode seed, so a seed and an init state give one pose.

use super::rng;
use crate::error::{Result, SimError};
use mujoco_rs::prelude::*;
use parry3d_f64::math::{Matrix, Pose, Rotation, Vector};
use parry3d_f64::shape::Cuboid;

/// How far (m) beyond the workspace regions' bounding rectangle a distractor may be placed.
pub const SPREAD: f64 = 0.05;
/// Largest height difference (m) between the five support rays.
pub const FLAT: f64 = 0.005;
/// Gap (m) between the object's lowest point and the support at t = 0 (it drops this far in the wait actions).
pub const CLEARANCE: f64 = 0.002;
/// Smallest distance (m) between the distractor's boxes and any other box.
pub const MARGIN: f64 = 0.01;
/// Candidate poses tried before giving up.
pub const ATTEMPTS: usize = 2000;

/// What the placement needs to know about the scene (ids in the compiled model).
#[derive(Debug, Clone)]
pub struct Placement {
    /// The distractor's root body.
    pub body: usize,
    /// Address of its free joint in qpos (7 values) and qvel (6 values).
    pub qpos: usize,
    /// Address of its free joint's dofs.
    pub dof: usize,
    /// Bodies that count as support (workspace body subtree, or the world body on the floor arena).
    pub support: Vec<usize>,
    /// World `[x0, y0, x1, y1]` the centre is drawn in.
    pub area: [f64; 4],
}

/// A posed box with its bounding-sphere radius.
#[derive(Debug, Clone, Copy)]
struct Obb {
    pose: Pose,
    half: Vector,
    radius: f64,
}

fn geom_box(m: &MjModel, d: &MjData<Box<MjModel>>, g: usize) -> Obb {
    let a = m.geom_aabb()[g];
    let x = d.geom_xmat()[g];
    // MuJoCo's xmat is row-major; glam's constructor takes columns.
    let r = Matrix::from_cols_array(&x).transpose();
    let c = Vector::from_array(d.geom_xpos()[g]) + r * Vector::new(a[0], a[1], a[2]);
    let half = Vector::new(a[3], a[4], a[5]);
    Obb {
        pose: Pose::from_parts(c, Rotation::from_mat3(&r)),
        half,
        radius: half.length(),
    }
}

fn collidable(m: &MjModel, g: usize) -> bool {
    (m.geom_contype()[g] | m.geom_conaffinity()[g]) != 0
        && m.geom_type()[g] != MjtGeomBase::mjGEOM_PLANE
}

/// Whether `body` is `root` or one of its descendants.
fn in_subtree(m: &MjModel, body: usize, root: usize) -> bool {
    let mut b = body;
    loop {
        if b == root {
            return true;
        }
        if b == 0 {
            return false;
        }
        b = usize::try_from(m.body_parentid()[b]).unwrap_or(0);
    }
}

/// Places the distractor for the current state of `d` and returns its free-joint qpos `[x, y, z, w, qx, qy, qz]`
/// (written into `d`, velocities zeroed, kinematics recomputed).
pub fn place(d: &mut MjData<Box<MjModel>>, p: &Placement, seed: u64) -> Result<[f64; 7]> {
    let m = d.model().clone();
    let far = 50.0;
    set_pose(d, p, [0.0, 0.0, far, 1.0, 0.0, 0.0, 0.0]);
    d.forward();
    let ngeom = m.geom_bodyid().len();
    let mine: Vec<usize> = (0..ngeom)
        .filter(|&g| collidable(&m, g))
        .filter(|&g| in_subtree(&m, usize::try_from(m.geom_bodyid()[g]).unwrap_or(0), p.body))
        .collect();
    if mine.is_empty() {
        return Err(SimError::Compose {
            message: "the distractor has no collision geoms".into(),
        });
    }
    // Local boxes (the root is world-aligned at (0, 0, far)).
    let lift = Vector::new(0.0, 0.0, far);
    let local: Vec<Obb> = mine
        .iter()
        .map(|&g| {
            let mut b = geom_box(&m, d, g);
            b.pose.translation -= lift;
            b
        })
        .collect();
    let (mut lo, mut hi) = (
        Vector::splat(f64::INFINITY),
        Vector::splat(f64::NEG_INFINITY),
    );
    for b in &local {
        for corner in 0..8 {
            let s = Vector::new(
                if corner & 1 == 0 { -1.0 } else { 1.0 },
                if corner & 2 == 0 { -1.0 } else { 1.0 },
                if corner & 4 == 0 { -1.0 } else { 1.0 },
            );
            let v = b.pose * (b.half * s);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let obstacles: Vec<Obb> = (0..ngeom)
        .filter(|&g| collidable(&m, g) && !mine.contains(&g))
        .filter(|&g| {
            let b = usize::try_from(m.geom_bodyid()[g]).unwrap_or(0);
            !p.support.contains(&b)
        })
        .map(|g| geom_box(&m, d, g))
        .collect();
    let mut r = rng::stream(seed, 0xD157_0001);
    let [x0, y0, x1, y1] = p.area;
    for _ in 0..ATTEMPTS {
        let x = rng::uniform(&mut r, x0 - SPREAD, x1 + SPREAD);
        let y = rng::uniform(&mut r, y0 - SPREAD, y1 + SPREAD);
        let yaw = rng::uniform(&mut r, 0.0, std::f64::consts::TAU);
        let rot = Rotation::from_rotation_z(yaw);
        let Some(top) = support_height(d, p, &m, x, y, rot, lo, hi) else {
            continue;
        };
        let t = Vector::new(x, y, top + CLEARANCE - lo.z);
        let body = Pose::from_parts(t, rot);
        if local.iter().all(|b| {
            let w = Obb {
                pose: body * b.pose,
                ..*b
            };
            obstacles.iter().all(|o| apart(&w, o))
        }) {
            let q = [t.x, t.y, t.z, rot.w, rot.x, rot.y, rot.z];
            set_pose(d, p, q);
            d.forward();
            return Ok(q);
        }
    }
    Err(SimError::Compose {
        message: format!(
            "no collision-free pose for the distractor in {ATTEMPTS} draws over x {x0:.3}…{x1:.3}, y {y0:.3}…{y1:.3}"
        ),
    })
}

/// Height of the support under the footprint, if all five rays hit it and it is flat.
#[allow(clippy::too_many_arguments)]
fn support_height(
    d: &mut MjData<Box<MjModel>>,
    p: &Placement,
    m: &MjModel,
    x: f64,
    y: f64,
    rot: Rotation,
    lo: Vector,
    hi: Vector,
) -> Option<f64> {
    let start = 5.0;
    let mut hits = [0.0; 5];
    let offsets = [
        (0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y)),
        (lo.x, lo.y),
        (lo.x, hi.y),
        (hi.x, lo.y),
        (hi.x, hi.y),
    ];
    for (h, (ox, oy)) in hits.iter_mut().zip(offsets) {
        let o = rot * Vector::new(ox, oy, 0.0);
        let (geom, dist) = d.ray(
            &[x + o.x, y + o.y, start],
            &[0.0, 0.0, -1.0],
            None,
            true,
            Some(p.body),
            None,
        );
        let b = usize::try_from(m.geom_bodyid()[geom?]).unwrap_or(0);
        if dist < 0.0 || !p.support.contains(&b) {
            return None;
        }
        *h = start - dist;
    }
    let (min, max) = hits
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), h| {
            (a.min(*h), b.max(*h))
        });
    (max - min <= FLAT).then_some(max)
}

fn apart(a: &Obb, b: &Obb) -> bool {
    let gap = (a.pose.translation - b.pose.translation).length() - a.radius - b.radius;
    if gap > MARGIN {
        return true;
    }
    let (ca, cb) = (Cuboid::new(a.half), Cuboid::new(b.half));
    // Cuboid–cuboid distance is always supported; an error would be a parry bug, treated as "too close".
    parry3d_f64::query::distance(&a.pose, &ca, &b.pose, &cb).is_ok_and(|d| d.distance >= MARGIN)
}

fn set_pose(d: &mut MjData<Box<MjModel>>, p: &Placement, q: [f64; 7]) {
    d.qpos_mut()[p.qpos..p.qpos + 7].copy_from_slice(&q);
    d.qvel_mut()[p.dof..p.dof + 6].fill(0.0);
}

/// The deepest contact distance (m, negative = penetration) among contacts that involve a geom of `body`'s
/// subtree; `None` when it touches nothing.
pub fn deepest_contact(d: &MjData<Box<MjModel>>, body: usize) -> Option<f64> {
    let m = d.model();
    let of = |g: i32| {
        usize::try_from(g)
            .ok()
            .map(|g| usize::try_from(m.geom_bodyid()[g]).unwrap_or(0))
            .is_some_and(|b| in_subtree(m, b, body))
    };
    d.contact()
        .iter()
        .filter(|c| of(c.geom[0]) || of(c.geom[1]))
        .map(|c| c.dist)
        .reduce(f64::min)
}
