//! The geometry of a side entry: how the object is held (fingers pointing into the opening, [`side_grasp`])
//! and where it goes and along which line ([`insert_path`]).

use crate::policy::expert::fixture::enclosure::Enclosure;
use crate::policy::expert::geometry::{Obb, Shape};
use crate::policy::expert::grasp::HandBox;
use nalgebra::{Point3, Vector2, Vector3};

/// Boxes whose nearest face lies this close behind the object's foremost point make its front part, metres.
pub const FRONT_BAND: f64 = 0.005;
/// How far behind the front part's foremost face the grip site goes, metres: the pads (centred 3.6 mm
/// behind the site, 16 mm long) then cover an 8 mm bar (the mug's handle).
pub const PAD_IN: f64 = 0.008;
/// Room kept between the open fingers and the rest of the object, metres.
pub const FINGER_ROOM: f64 = 0.004;
/// Half the open fingers' span plus a finger's half width, metres (as [`GraspConfig::finger_reach`]).
///
/// [`GraspConfig::finger_reach`]: crate::policy::expert::grasp::GraspConfig::finger_reach
pub const FINGER_REACH: f64 = 0.045;
/// Depth of the hand behind its underside, metres (robosuite's Panda hand: the flange is 9.7 cm behind the
/// grip site, the underside 3.9 cm).
pub const HAND_DEPTH: f64 = 0.058;
/// Air between the object and the closed door's inner face, metres.
pub const DOOR_CLEAR: f64 = 0.015;
/// Air between the object and the enclosure's walls, metres.
pub const WALL_CLEAR: f64 = 0.01;
/// Height of the object's bottom above the floor while it slides in, metres.
pub const SLIDE_GAP: f64 = 0.012;
/// Height of the object's bottom above the floor when it is let go, metres.
pub const RELEASE_GAP: f64 = 0.004;
/// How much less room the hand may have on the way in than on the carry there, metres: in, the palm's 20 cm
/// (as a box) pass between walls 20.7 cm apart with its front edge a centimetre inside, which every offset
/// shares; on the carry an open door's edge can stand in its way.
pub const INSIDE_SLACK: f64 = 0.01;
/// Room that stops counting when the across offset is chosen, metres.
pub const ROOM_CAP: f64 = 0.03;
/// Pitch of the hand from upright about its closing axis, radians: 45°, the fingers pointing down into the
/// opening. Pitched 90° (fingers level) the hand and the wrist behind it hung low enough to meet the other mug
/// standing 20 cm behind the handle (libero_10 task 9 init 0: the hand, or link 6 with the other roll).
pub const PITCH: f64 = std::f64::consts::FRAC_PI_4;

/// The finger axis (from the hand to the fingertips) of a hand pitched by [`PITCH`] towards `along`.
pub fn finger_axis(along: Vector3<f64>) -> Vector3<f64> {
    along * PITCH.sin() - Vector3::z() * PITCH.cos()
}

/// The hand's third axis (across the palm, perpendicular to the closing and finger axes), pointing up.
pub fn palm_axis(along: Vector3<f64>) -> Vector3<f64> {
    along * PITCH.cos() + Vector3::z() * PITCH.sin()
}

/// A grasp from the side: the fingers point horizontally along `along` and close across it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideGrasp {
    /// Grip-site target, world frame.
    pub point: Point3<f64>,
    /// Horizontal unit the fingers point along.
    pub along: Vector3<f64>,
    /// Width of what the fingers close on, metres.
    pub width: f64,
}

/// The grasp of an object of `shape` from the side, the fingers pointing towards horizontal unit `along` (the
/// hand pitched by [`PITCH`]): the part of it nearest the hand (its boxes within [`FRONT_BAND`] of the
/// foremost point: the mug's handle) is taken across, [`PAD_IN`] behind its front, at the middle of its
/// height, if it is at most `max_width` across, the fingertips stay `lift` above the object's bottom, and the
/// open fingers keep [`FINGER_ROOM`] from the rest of the object. `None` when no such part exists.
pub fn side_grasp(
    shape: &Shape,
    along: Vector3<f64>,
    max_width: f64,
    hand: &HandBox,
    lift: f64,
) -> Option<SideGrasp> {
    let along = Vector3::new(along.x, along.y, 0.0).try_normalize(1e-9)?;
    let across = Vector3::z().cross(&along);
    let (bottom, _) = shape.bounds()?;
    let s_min = |b: &Obb| {
        b.corners()
            .map(|p| p.coords.dot(&along))
            .fold(f64::INFINITY, f64::min)
    };
    let front = shape.boxes.iter().map(s_min).fold(f64::INFINITY, f64::min);
    let (part, rest): (Vec<&Obb>, Vec<&Obb>) = shape
        .boxes
        .iter()
        .partition(|b| s_min(b) <= front + FRONT_BAND);
    let pts: Vec<Point3<f64>> = part.iter().flat_map(|b| b.corners()).collect();
    let span = |f: &dyn Fn(&Point3<f64>) -> f64| {
        pts.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (t_lo, t_hi) = span(&|p| p.coords.dot(&across));
    let (z_lo, z_hi) = span(&|p| p.z);
    let width = t_hi - t_lo;
    if width > max_width {
        return None;
    }
    let d = finger_axis(along);
    // The lowest of the fingertips (1 cm past the site, 1 cm thick) and the palm's lower front edge.
    let tip = 0.01 * (PITCH.cos() + PITCH.sin());
    let palm = hand.half_across * PITCH.sin() - hand.bottom * PITCH.cos();
    let z_min = bottom.z + lift + tip.max(palm);
    let z = (0.5 * (z_lo + z_hi)).max(z_min);
    if z > z_hi - 0.008 {
        return None;
    }
    let s = front + PAD_IN;
    let t = 0.5 * (t_lo + t_hi);
    let point = Point3::from(along * s + across * t + Vector3::z() * z);
    // Each open finger's centre line, from the hand's underside to the tip 1 cm past the site.
    let clear = [-1.0, 1.0].iter().all(|side| {
        (0..=5).all(|k| {
            let p = point
                + across * (side * FINGER_REACH)
                + d * (0.01 - (hand.bottom + 0.01) * f64::from(k) / 5.0);
            rest.iter().all(|b| b.distance(&p) >= FINGER_ROOM)
        })
    });
    clear.then_some(SideGrasp {
        point,
        along,
        width,
    })
}

/// Where the object goes in and how: its origin's horizontal positions outside the opening (`pre`) and in
/// place (`at`), and the heights of its bottom while it slides and when it is let go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InsertPath {
    /// The origin, horizontally, before going in: the whole object outside the front plane.
    pub pre: Vector2<f64>,
    /// The origin, horizontally, in place.
    pub at: Vector2<f64>,
    /// Height of the object's bottom while it slides in.
    pub slide: f64,
    /// Height of the object's bottom when it is let go.
    pub release: f64,
    /// The hand's least room from the fixture on the way in (capped at [`ROOM_CAP`]), metres.
    pub room: f64,
}

/// The object, as its horizontal outline (offsets from its origin, as the expert's `world::outline` gives it),
/// its height, and how the grip site sits relative to its origin and bottom.
#[derive(Debug, Clone, Copy)]
pub struct Held<'a> {
    /// Horizontal outline, offsets from the origin.
    pub outline: &'a [Vector2<f64>],
    /// Its origin now, horizontally.
    pub origin: Vector2<f64>,
    /// Height from its bottom to its top.
    pub height: f64,
    /// The grip site relative to the origin (horizontally) and the bottom (vertically).
    pub grip: Vector3<f64>,
}

/// The path into enclosure `enc` for the object `held` (carried without turning, the fingers pointing along
/// `-enc.out`) by `hand`, avoiding `fixture` (all the fixture's boxes, the door as it stands): as deep as the
/// closed door leaves [`DOOR_CLEAR`] behind it, and across at the offset (5 mm steps between the side walls'
/// [`WALL_CLEAR`]) where the hand and the object keep most room from `fixture` from the origin now to `pre`
/// and on to `at` (capped at [`ROOM_CAP`]; among equals the one nearest the middle). `None` if the object
/// does not fit inside.
pub fn insert_path(
    enc: &Enclosure,
    held: &Held<'_>,
    hand: &HandBox,
    fixture: &[Obb],
) -> Option<InsertPath> {
    let (out, across) = (enc.out.xy(), enc.across().xy());
    let ext = |u: Vector2<f64>| {
        held.outline
            .iter()
            .map(|o| o.dot(&u))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (r_out, r_in) = (ext(out), ext(-out));
    let (r_hi, r_lo) = (ext(across), ext(-across));
    let a = enc.front - DOOR_CLEAR - r_out;
    let (b_lo, b_hi) = (
        enc.sides.0 + WALL_CLEAR + r_lo,
        enc.sides.1 - WALL_CLEAR - r_hi,
    );
    let slide = enc.floor + SLIDE_GAP;
    if a - r_in < -enc.back + WALL_CLEAR || b_lo > b_hi || slide + held.height > enc.ceiling - 0.005
    {
        return None;
    }
    let c = enc.center.xy().coords;
    let pre_a = enc.front + WALL_CLEAR + r_in;
    let grip_z = slide + held.grip.z;
    let (d, up) = (finger_axis(-enc.out), palm_axis(-enc.out));
    let room_on = |origin: Vector2<f64>| {
        let g = origin + held.grip.xy();
        let g = Point3::new(g.x, g.y, grip_z);
        let mut room = ROOM_CAP;
        for i in -4..=4 {
            for j in -1..=1 {
                for k in 0..=2 {
                    let p = g
                        + enc.across() * (hand.half_along * f64::from(i) / 4.0)
                        + up * (hand.half_across * f64::from(j))
                        - d * (hand.bottom + HAND_DEPTH * f64::from(k) / 2.0);
                    room = fixture.iter().map(|b| b.distance(&p)).fold(room, f64::min);
                }
            }
        }
        for o in held.outline {
            let p = origin + o;
            for z in [
                slide + 0.005,
                slide + 0.5 * held.height,
                slide + held.height,
            ] {
                let p = Point3::new(p.x, p.y, z);
                room = fixture.iter().map(|b| b.distance(&p)).fold(room, f64::min);
            }
        }
        room
    };
    let mut best: Option<(f64, f64, InsertPath)> = None;
    let steps = ((b_hi - b_lo) / 0.005).floor() as i32;
    for n in 0..=steps {
        let b = b_lo + 0.005 * f64::from(n);
        let at = c + out * a + across * b;
        let pre = c + out * pre_a + across * b;
        let (mut carry, mut slide_in) = (ROOM_CAP, ROOM_CAP);
        for k in 0..=10 {
            let f = f64::from(k) / 10.0;
            carry = carry.min(room_on(held.origin + (pre - held.origin) * f));
            slide_in = slide_in.min(room_on(pre + (at - pre) * f));
        }
        let room = carry.min(slide_in + INSIDE_SLACK);
        let mid = (b - 0.5 * (b_lo + b_hi)).abs();
        let better = best
            .as_ref()
            .is_none_or(|(r, m, _)| room > r + 1e-3 || (room > r - 1e-3 && mid < *m));
        if better {
            best = Some((
                room,
                mid,
                InsertPath {
                    pre,
                    at,
                    slide,
                    release: enc.floor + RELEASE_GAP,
                    room,
                },
            ));
        }
    }
    best.map(|(_, _, p)| p)
}
