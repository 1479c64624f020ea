//! The `agentview` pose of a LIBERO-plus variant, by LIBERO-plus's own recipe
//! (`envs/problems/libero_*_manipulation.py`, `<Class>._setup_camera` with the module functions
//! `rotate_around_y`, `rotate_around_z`, `scale_distance_from_pivot`), including its rounding of position and
//! quaternion to 4 decimals after every operation (Python `round(x, 4)`). Every LIBERO-plus scene goes through
//! it, so even a nominal view (`0_0_100_0_0`, and every non-`_view_` variant) has the rounded pose, about
//! 5e-5 m from LIBERO's. The rotations follow scipy's `Rotation` arithmetic (`from_rotvec`, `from_euler`,
//! `*`, `apply`, `as_quat`); MuJoCo then normalises the written quaternion when it compiles the scene.

use super::name::View;
use crate::bddl::ProblemClass;
use crate::perturb::camera::PIVOT;
use crate::perturb::CameraPose;

/// `pos_av`, `quat_av` (w x y z) of the class's `_setup_camera`, as written there (not normalised).
pub fn nominal_agentview(class: ProblemClass) -> CameraPose {
    const TABLE_Q: [f64; 4] = [
        0.6380177736282349,
        0.3048497438430786,
        0.30484986305236816,
        0.6380177736282349,
    ];
    const FLOOR_Q: [f64; 4] = [
        0.6182166934013367,
        0.3432307541370392,
        0.3432314395904541,
        0.6182177066802979,
    ];
    let (pos, quat) = match class {
        ProblemClass::Tabletop | ProblemClass::Kitchen => {
            ([0.6586131746834771, 0.0, 1.6103500240372423], TABLE_Q)
        }
        ProblemClass::Study => ([0.4586131746834771, 0.0, 1.6103500240372423], TABLE_Q),
        ProblemClass::Floor => ([0.8965773716836134, 5.216182733499864e-07, 0.65], FLOOR_Q),
        ProblemClass::LivingRoom => ([0.6065773716836134, 0.0, 0.96], FLOOR_Q),
    };
    CameraPose { pos, quat }
}

/// Python's `round(x, 4)`: the correctly rounded 4-decimal value, ties to even (Rust's `{:.4}` formats the
/// exact binary value with the same rule).
pub fn py_round4(x: f64) -> f64 {
    format!("{x:.4}").parse().unwrap_or(x)
}

/// A scipy rotation as a quaternion `[x, y, z, w]` (scipy's order).
type Q = [f64; 4];

/// `Rotation.from_quat` of a `[w, x, y, z]` list: reordered and normalised.
fn from_wxyz(q: [f64; 4]) -> Q {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    [q[1] / n, q[2] / n, q[3] / n, q[0] / n]
}

/// `Rotation.from_rotvec(v)`.
fn from_rotvec(v: [f64; 3]) -> Q {
    let angle = v.iter().map(|c| c * c).sum::<f64>().sqrt();
    let scale = if angle <= 1e-3 {
        let a2 = angle * angle;
        0.5 - a2 / 48.0 + a2 * a2 / 3840.0
    } else {
        (angle / 2.0).sin() / angle
    };
    [
        scale * v[0],
        scale * v[1],
        scale * v[2],
        (angle / 2.0).cos(),
    ]
}

/// `Rotation.from_euler('z', deg, degrees=True)`.
fn about_z(deg: f64) -> Q {
    let half = deg.to_radians() / 2.0;
    [0.0, 0.0, half.sin(), half.cos()]
}

/// `Rotation.from_rotvec(np.radians(-deg) * [0, 1, 0])`, as `rotate_around_y` makes it.
fn about_y(deg: f64) -> Q {
    from_rotvec([0.0, (-deg).to_radians(), 0.0])
}

/// `p * q` (scipy `_compose_quat`: apply q, then p).
fn compose(p: Q, q: Q) -> Q {
    let cross = [
        p[1] * q[2] - p[2] * q[1],
        p[2] * q[0] - p[0] * q[2],
        p[0] * q[1] - p[1] * q[0],
    ];
    [
        p[3] * q[0] + q[3] * p[0] + cross[0],
        p[3] * q[1] + q[3] * p[1] + cross[1],
        p[3] * q[2] + q[3] * p[2] + cross[2],
        p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2],
    ]
}

/// `Rotation.apply(v)` (through the rotation matrix, as scipy does).
fn apply(q: Q, v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = q;
    let m = [
        [
            x * x - y * y - z * z + w * w,
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            -x * x + y * y - z * z + w * w,
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            -x * x - y * y + z * z + w * w,
        ],
    ];
    std::array::from_fn(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// `rot * Rotation.from_quat(quat)` back to a rounded `[w, x, y, z]` list.
fn rotate_quat(rot: Q, quat: [f64; 4]) -> [f64; 4] {
    let c = compose(rot, from_wxyz(quat));
    [c[3], c[0], c[1], c[2]].map(py_round4)
}

/// The variant's `agentview` pose as LIBERO-plus writes it into the scene (before MuJoCo normalises the
/// quaternion): the recipe of the module docs on `class`'s nominal pose with `view`'s five numbers, each used
/// as `int(…)` degrees (so 350 is a rotation by 350°, i.e. −10°) and the scale as `S/100`.
pub fn agentview_pose(class: ProblemClass, view: &View) -> CameraPose {
    let nominal = nominal_agentview(class);
    let pivot = PIVOT;
    let (mut pos, mut quat) = (nominal.pos, nominal.quat);
    if view.elevation != 0 {
        let r = about_y(f64::from(view.elevation));
        let t = [pos[0] - pivot[0], pos[1] - pivot[1], pos[2] - pivot[2]];
        let p = apply(r, t);
        pos = [p[0] + pivot[0], p[1] + pivot[1], p[2] + pivot[2]].map(py_round4);
        quat = rotate_quat(r, quat);
    }
    let r = about_z(f64::from(view.azimuth));
    pos = apply(r, pos).map(py_round4);
    quat = rotate_quat(r, quat);
    // `float(int(S) / 100) != 1.0`.
    let scale = f64::from(view.scale_pct) / 100.0;
    if scale != 1.0 {
        pos = std::array::from_fn(|i| py_round4(pivot[i] + (pos[i] - pivot[i]) * scale));
        quat = quat.map(py_round4);
    }
    if view.rot_z != 0 {
        quat = rotate_quat(about_z(f64::from(view.rot_z)), quat);
    }
    if view.rot_y != 0 {
        quat = rotate_quat(about_y(f64::from(view.rot_y)), quat);
    }
    CameraPose { pos, quat }
}

/// `q / ‖q‖`, as MuJoCo's compiler normalises a written quaternion (`mju_normalize4`).
pub fn normalized(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}
