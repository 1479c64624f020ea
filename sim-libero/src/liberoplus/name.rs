//! A LIBERO-plus variant name → its base task, category, parameters and level.
//!
//! Grammar (every name of the four evaluation suites has one of these shapes; suffixes are matched at the end,
//! so base names that contain `_table_` themselves, such as `…_from_table_center_…`, parse):
//!
//! | suffix | [`Params`] | category |
//! |---|---|---|
//! | `_view_A_E_S_RZ_RY_initstate_0` (camera not nominal) | `View` | camera |
//! | `_view_0_0_100_0_0_initstate_K`, K ≥ 1 | `View` | robot init |
//! | `_view_0_0_100_0_0_initstate_0_noise_K` | `View` with noise | sensor noise |
//! | `_language_K_view_0_0_100_0_0_initstate_0` | `Language` | language |
//! | `_light_K` | `Light` | light |
//! | `_table_K`, `_tb_K` | `Table`, `TableWall` | background |
//! | `_add_K`, `_levelK_sampleN` (libero_goal: `_moved_levelK_sampleN`) | `Add`, `Shift` | layout |
//!
//! Any other shape, and a view that perturbs both camera and robot (none does), is an error naming the variant.

use crate::perturb::Category;
use serde::{Deserialize, Serialize};

/// The five camera numbers and the robot init of a `_view_` suffix, as written (degrees 0…359, so 350 is
/// −10°; scale in percent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct View {
    /// `horizon_view`: rotation of the camera about the world z axis through the table centre, degrees.
    pub azimuth: u32,
    /// `vertical_view`: rotation about the world y axis, degrees.
    pub elevation: u32,
    /// `scale_factor` × 100: distance from the pivot, percent.
    pub scale_pct: u32,
    /// `end_point_rot`: rotation of the camera's own orientation about z, degrees.
    pub rot_z: u32,
    /// `end_point_vertical`: rotation of the camera's own orientation about y, degrees.
    pub rot_y: u32,
    /// `initstate`: 0 for the default Panda, K ≥ 1 for `MountedPandaK`'s `init_qpos`.
    pub robot_init: u32,
}

impl View {
    /// Whether the camera numbers are LIBERO's agentview (0 0 100 0 0).
    pub fn camera_nominal(&self) -> bool {
        (
            self.azimuth,
            self.elevation,
            self.scale_pct,
            self.rot_z,
            self.rot_y,
        ) == (0, 0, 100, 0, 0)
    }
}

/// The parameters a variant's name carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Params {
    /// `_view_…_initstate_K[_noise_N]`.
    View {
        /// Camera and robot init.
        view: View,
        /// `noise` 1…50, 0 for none.
        noise: u32,
    },
    /// `_language_K_view_…`.
    Language {
        /// The paraphrase's number.
        k: u32,
        /// The view part (always nominal).
        view: View,
    },
    /// `_light_K`.
    Light {
        /// The light scene's number.
        k: u32,
    },
    /// `_table_K`: a table texture.
    Table {
        /// The scene's number.
        k: u32,
    },
    /// `_tb_K`: a table and wall texture.
    TableWall {
        /// The scene's number.
        k: u32,
    },
    /// `_add_K`: new objects added.
    Add {
        /// The variant's number.
        k: u32,
    },
    /// `_levelK_sampleN`: the task's objects moved.
    Shift {
        /// LIBERO-plus's own shift level, 1…5.
        level: u32,
        /// Sample number.
        sample: u32,
    },
}

/// A parsed variant name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParsedName {
    /// The LIBERO task the variant perturbs (its BDDL stem).
    pub base: String,
    /// The parameters.
    pub params: Params,
}

/// A signed angle in (−180, 180] from a name's 0…359 degrees.
pub fn signed_degrees(d: u32) -> i64 {
    let d = i64::from(d) % 360;
    if d > 180 {
        d - 360
    } else {
        d
    }
}

fn num(s: &str) -> Option<u32> {
    (!s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()))
        .then(|| s.parse().ok())
        .flatten()
}

/// `A_E_S_RZ_RY_initstate_K[_noise_N]` → view and noise.
fn view(rest: &str) -> Option<(View, u32)> {
    let (angles, init) = rest.split_once("_initstate_")?;
    let (init, noise) = match init.split_once("_noise_") {
        Some((i, n)) => (i, num(n).filter(|n| *n > 0)?),
        None => (init, 0),
    };
    let a: Vec<u32> = angles.split('_').map(num).collect::<Option<_>>()?;
    let [azimuth, elevation, scale_pct, rot_z, rot_y] = a[..] else {
        return None;
    };
    Some((
        View {
            azimuth,
            elevation,
            scale_pct,
            rot_z,
            rot_y,
            robot_init: num(init)?,
        },
        noise,
    ))
}

/// Parses a variant name; `Err` says what is wrong.
pub fn parse_name(name: &str) -> std::result::Result<ParsedName, String> {
    let bad = || format!("variant {name:?} has no shape LIBERO-plus uses");
    let done = |base: &str, params| {
        if base.is_empty() {
            Err(bad())
        } else {
            Ok(ParsedName {
                base: base.to_string(),
                params,
            })
        }
    };
    if let Some(i) = name.rfind("_language_") {
        let rest = &name[i + "_language_".len()..];
        let (k, v) = rest.split_once("_view_").ok_or_else(bad)?;
        let (view, noise) = view(v).ok_or_else(bad)?;
        if noise != 0 || !view.camera_nominal() || view.robot_init != 0 {
            return Err(format!("language variant {name:?} also perturbs the view"));
        }
        return done(
            &name[..i],
            Params::Language {
                k: num(k).ok_or_else(bad)?,
                view,
            },
        );
    }
    if let Some(i) = name.rfind("_view_") {
        let (view, noise) = view(&name[i + "_view_".len()..]).ok_or_else(bad)?;
        let perturbed = [!view.camera_nominal(), view.robot_init != 0, noise != 0];
        if perturbed.iter().filter(|p| **p).count() != 1 {
            return Err(format!(
                "view variant {name:?} perturbs {} of camera, robot init and noise (LIBERO-plus's perturb one)",
                perturbed.iter().filter(|p| **p).count()
            ));
        }
        return done(&name[..i], Params::View { view, noise });
    }
    let (head, last) = name.rsplit_once('_').ok_or_else(bad)?;
    if let Some(sample) = last.strip_prefix("sample").and_then(num) {
        let (base, level) = head.rsplit_once('_').ok_or_else(bad)?;
        // libero_goal writes `<task>_moved_levelK_sampleN` (185 variants): `moved` is part of the marker.
        let base = base.strip_suffix("_moved").unwrap_or(base);
        let level = level
            .strip_prefix("level")
            .and_then(num)
            .filter(|l| (1..=5).contains(l))
            .ok_or_else(bad)?;
        return done(base, Params::Shift { level, sample });
    }
    let k = num(last).ok_or_else(bad)?;
    let (base, kind) = head.rsplit_once('_').ok_or_else(bad)?;
    let params = match kind {
        "light" => Params::Light { k },
        "table" => Params::Table { k },
        "tb" => Params::TableWall { k },
        "add" => Params::Add { k },
        _ => return Err(bad()),
    };
    done(base, params)
}

impl Params {
    /// The perturbation category (LIBERO-plus's seven; see the module docs).
    pub fn category(&self) -> Category {
        match self {
            Params::View { noise, .. } if *noise != 0 => Category::SensorNoise,
            Params::View { view, .. } if view.robot_init != 0 => Category::RobotInit,
            Params::View { .. } => Category::Camera,
            Params::Language { .. } => Category::Language,
            Params::Light { .. } => Category::Light,
            Params::Table { .. } | Params::TableWall { .. } => Category::Background,
            Params::Add { .. } | Params::Shift { .. } => Category::Layout,
        }
    }

    /// The difficulty level 1…5 by this crate's rule (`liberoplus` module docs, "Levels").
    pub fn level(&self) -> u8 {
        let clamp = |x: f64| x.ceil().clamp(1.0, 5.0) as u8;
        match self {
            Params::View { noise, .. } if *noise != 0 => {
                clamp(f64::from((noise - 1) % 10 + 1) / 2.0)
            }
            Params::View { view, .. } if view.robot_init != 0 => {
                clamp(f64::from(view.robot_init) / 100.0)
            }
            Params::View { view, .. } => {
                let deg = |d: u32, full: f64| signed_degrees(d).unsigned_abs() as f64 / full;
                let d = [
                    deg(view.azimuth, 75.0),
                    deg(view.elevation, 75.0),
                    (f64::from(view.scale_pct) - 100.0).abs() / 100.0,
                    deg(view.rot_z, 10.0),
                    deg(view.rot_y, 10.0),
                ]
                .into_iter()
                .fold(0.0, f64::max);
                clamp(5.0 * d)
            }
            Params::Shift { level, .. } => (*level).clamp(1, 5) as u8,
            _ => 1,
        }
    }
}
