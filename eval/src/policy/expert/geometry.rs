//! An instance's collision geometry in world coordinates, read from the MuJoCo model and data: every
//! collision geom (group 0, with a contact type or affinity) of the instance's root subtree as an oriented box
//! (`geom_aabb`, the geom's own bounding box in its frame, which is exact for LIBERO's box-decomposed objects
//! and conservative for meshes), and the queries the expert needs: extent, corner points, the surface height
//! under a vertical line.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Point3, Vector2, Vector3};

/// One geom as an oriented box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    /// Centre, world frame, metres.
    pub center: Point3<f64>,
    /// Box axes as columns, world frame.
    pub rot: Matrix3<f64>,
    /// Half sizes along the box axes, metres.
    pub half: Vector3<f64>,
}

impl Obb {
    /// The axis-aligned box between corners `lo` and `hi` (for tests).
    #[cfg(test)]
    pub(crate) fn aabb(lo: [f64; 3], hi: [f64; 3]) -> Self {
        Self {
            center: Point3::from(std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]))),
            rot: nalgebra::Matrix3::identity(),
            half: Vector3::from(std::array::from_fn(|a| 0.5 * (hi[a] - lo[a]))),
        }
    }

    /// The eight corners.
    pub fn corners(&self) -> impl Iterator<Item = Point3<f64>> + '_ {
        (0..8).map(move |i| {
            let s = Vector3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            self.center + self.rot * self.half.component_mul(&s)
        })
    }

    /// Where the line `origin + t·dir` enters and leaves the box, `(t_in, t_out)` (slab test in box frame).
    pub fn line_hit(&self, origin: Point3<f64>, dir: Vector3<f64>) -> Option<(f64, f64)> {
        let a = self.rot.transpose() * (origin - self.center);
        let d = self.rot.transpose() * dir;
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            if d[k].abs() < 1e-12 {
                if a[k].abs() > self.half[k] {
                    return None;
                }
            } else {
                let t1 = (-self.half[k] - a[k]) / d[k];
                let t2 = (self.half[k] - a[k]) / d[k];
                lo = lo.max(t1.min(t2));
                hi = hi.min(t1.max(t2));
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    /// The top of the box on the vertical line through `xy`, if the line meets it.
    pub fn top_at(&self, xy: Vector2<f64>) -> Option<f64> {
        self.line_hit(Point3::new(xy.x, xy.y, 0.0), Vector3::z())
            .map(|(_, hi)| hi)
    }

    /// Euclidean distance from `p` to the box (0 inside).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        let a = self.rot.transpose() * (p - self.center);
        let out = Vector3::from_fn(|k, _| (a[k].abs() - self.half[k]).max(0.0));
        out.norm()
    }
}

/// The collision geometry of one instance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Shape {
    /// Its boxes.
    pub boxes: Vec<Obb>,
}

impl Shape {
    /// The collision geoms of the subtree rooted at body `root`.
    pub fn of_body(model: &MjModel, data: &MjData<Box<MjModel>>, root: usize) -> Self {
        let body_root = model.body_rootid();
        let geom_body = model.geom_bodyid();
        let (group, contype, conaff) = (
            model.geom_group(),
            model.geom_contype(),
            model.geom_conaffinity(),
        );
        let (aabb, xpos, xmat) = (model.geom_aabb(), data.geom_xpos(), data.geom_xmat());
        let mut boxes = Vec::new();
        for g in 0..geom_body.len() {
            let b = usize::try_from(geom_body[g]).unwrap_or(0);
            let r = usize::try_from(body_root[b]).unwrap_or(0);
            if r != root || group[g] != 0 || (contype[g] == 0 && conaff[g] == 0) {
                continue;
            }
            let m = xmat[g];
            let rot = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
            let local = Vector3::new(aabb[g][0], aabb[g][1], aabb[g][2]);
            boxes.push(Obb {
                center: Point3::from(xpos[g]) + rot * local,
                rot,
                half: Vector3::new(aabb[g][3], aabb[g][4], aabb[g][5]),
            });
        }
        Self { boxes }
    }

    /// Whether there is no geometry.
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    /// All box corners.
    pub fn points(&self) -> impl Iterator<Item = Point3<f64>> + '_ {
        self.boxes.iter().flat_map(Obb::corners)
    }

    /// Axis-aligned bounds `(min, max)`; `None` without geometry.
    pub fn bounds(&self) -> Option<(Point3<f64>, Point3<f64>)> {
        let mut it = self.points();
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.inf(&p), hi.sup(&p))))
    }

    /// The highest surface on the vertical line through `xy`.
    pub fn top_at(&self, xy: Vector2<f64>) -> Option<f64> {
        self.boxes
            .iter()
            .filter_map(|b| b.top_at(xy))
            .max_by(f64::total_cmp)
    }

    /// Distance from `p` to the nearest box (infinite without geometry).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.boxes
            .iter()
            .map(|b| b.distance(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// The wall met first by a horizontal line at height `z` coming from far out along `u` towards `center`:
    /// its outer and inner surfaces as distances from `center` along `u`.
    pub fn wall_along(&self, center: Vector2<f64>, u: Vector2<f64>, z: f64) -> Option<(f64, f64)> {
        const FAR: f64 = 1.0;
        let origin = Point3::new(center.x + u.x * FAR, center.y + u.y * FAR, z);
        let dir = Vector3::new(-u.x, -u.y, 0.0);
        self.boxes
            .iter()
            .filter_map(|b| b.line_hit(origin, dir))
            .filter(|(_, t_out)| *t_out >= 0.0)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(t_in, t_out)| (FAR - t_in, FAR - t_out))
    }

    /// The extent `(min, max)` of the points along horizontal unit direction `u`, counting only points above
    /// height `z_min` and within `band` metres of the line through `origin` along `u`.
    pub fn extent_along(
        &self,
        origin: Vector2<f64>,
        u: Vector2<f64>,
        band: f64,
        z_min: f64,
    ) -> Option<(f64, f64)> {
        let perp = Vector2::new(-u.y, u.x);
        let mut out: Option<(f64, f64)> = None;
        for p in self.points().filter(|p| p.z >= z_min) {
            let d = Vector2::new(p.x, p.y) - origin;
            if d.dot(&perp).abs() > band {
                continue;
            }
            let s = d.dot(&u);
            out = Some(out.map_or((s, s), |(lo, hi)| (lo.min(s), hi.max(s))));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn rot_z(a: f64) -> Matrix3<f64> {
        *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix()
    }

    #[test]
    fn axis_aligned_top() {
        let b = Obb {
            center: Point3::new(0.0, 0.0, 1.0),
            rot: Matrix3::identity(),
            half: Vector3::new(0.1, 0.2, 0.05),
        };
        assert_eq!(b.top_at(Vector2::new(0.05, -0.1)), Some(1.05));
        assert_eq!(b.top_at(Vector2::new(0.11, 0.0)), None);
        let s = Shape { boxes: vec![b] };
        let (lo, hi) = s.bounds().unwrap();
        assert!((lo - Point3::new(-0.1, -0.2, 0.95)).norm() < 1e-12);
        assert!((hi - Point3::new(0.1, 0.2, 1.05)).norm() < 1e-12);
        let (a, c) = s
            .extent_along(Vector2::zeros(), Vector2::new(0.0, 1.0), 0.2, 0.0)
            .unwrap();
        assert!((a + 0.2).abs() < 1e-12 && (c - 0.2).abs() < 1e-12);
    }

    proptest! {
        /// A tilted box's top on a line through its footprint lies between its lowest and highest corner, and
        /// the line through its centre meets it.
        #[test]
        fn tilted_top_within_corners(yaw in -3.0f64..3.0, tilt in -0.6f64..0.6, x in -0.05f64..0.05, y in -0.05f64..0.05) {
            let rot = rot_z(yaw) * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), tilt).matrix();
            let b = Obb { center: Point3::new(0.3, -0.2, 0.9), rot, half: Vector3::new(0.04, 0.06, 0.02) };
            let z = b.top_at(Vector2::new(0.3, -0.2)).unwrap();
            prop_assert!(z > 0.9);
            if let Some(z) = b.top_at(Vector2::new(0.3 + x, -0.2 + y)) {
                let zs: Vec<f64> = b.corners().map(|p| p.z).collect();
                let (lo, hi) = zs.iter().fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
                prop_assert!(z >= lo - 1e-9 && z <= hi + 1e-9);
            }
        }
    }
}
