//! LIBERO-plus's seven perturbation dimensions as data, and the benchmark manifest built from them.
//!
//! A [`Perturbation`] is plain serde data, composable with any task and init state; [`Perturbation::None`] is the
//! nominal scene. None of them touches the BDDL goal. Where the values come from (LIBERO-plus's public code,
//! `github:sylvestf/LIBERO-plus` at 4976dc3, and LIBERO-PRO's `_lan` BDDL files) is said in each module.
//!
//! - [`camera`]: viewpoint → `agentview` pose ([`camera_pose`]).
//! - [`robot_init`]: `q_default + 0.1·k·u/‖u‖` ([`RobotInitPerturb`]).
//! - [`language`]: LIBERO-PRO's paraphrased instructions ([`paraphrase`]).
//! - [`light`]: light intensity, direction, colour, shadows ([`LightPerturb`]).
//! - [`background`]: table and wall textures ([`BackgroundPerturb`]).
//! - [`noise`]: ImageNet-C corruptions of the third-person image ([`SensorNoise`]).
//! - [`layout`]: region shifts and distractors ([`LayoutPerturb`], [`region_shift`]).
//! - [`scene`]: the compose-time edits (background textures, the distractor body); [`place`]: the distractor's
//!   collision-free pose (parry3d). `Env::with_perturbation` applies all of them to a live scene.
//! - [`manifest`]: the deterministic benchmark episode list ([`Manifest`], [`ManifestConfig`]);
//!   [`Manifest::check_tasks`] checks its tasks against the installed data.
//! - [`rng`]: seeded streams shared by all of them.

pub mod background;
pub mod camera;
pub mod language;
pub mod layout;
pub mod light;
pub mod manifest;
mod manifest_tasks;
pub mod noise;
mod noise_fog;
pub mod place;
pub mod rng;
pub mod robot_init;
pub mod scene;

pub use background::BackgroundPerturb;
pub use camera::{camera_pose, CameraPerturb, CameraPose};
pub use language::paraphrase;
pub use layout::{region_shift, shift_regions, LayoutPerturb};
pub use light::LightPerturb;
pub use manifest::{Episode, Manifest, ManifestConfig, PAPER_MAX_STEPS};
pub use noise::{NoiseKind, SensorNoise};
pub use robot_init::{RobotInitPerturb, DEFAULT_QPOS};

use crate::error::{Result, SimError};
use crate::render::RgbImage;
use serde::{Deserialize, Serialize};

/// One perturbation of a LIBERO scene (JSON: `{"category": "camera", ...}`). A field the variant does not
/// have is an error, not ignored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "category", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum Perturbation {
    /// The nominal scene.
    #[serde(deserialize_with = "no_fields")]
    None,
    /// Camera viewpoint.
    Camera(CameraPerturb),
    /// Robot initial joint configuration.
    RobotInit(RobotInitPerturb),
    /// A paraphrased instruction given to the policy (the goal is unchanged).
    Language {
        /// The instruction text.
        instruction: String,
    },
    /// Scene lights.
    Light(LightPerturb),
    /// Table and wall textures.
    Background(BackgroundPerturb),
    /// Corruption of the third-person image.
    SensorNoise(SensorNoise),
    /// Object layout.
    Layout(LayoutPerturb),
}

impl Perturbation {
    /// The category of this perturbation.
    pub fn category(&self) -> Category {
        match self {
            Perturbation::None => Category::None,
            Perturbation::Camera(_) => Category::Camera,
            Perturbation::RobotInit(_) => Category::RobotInit,
            Perturbation::Language { .. } => Category::Language,
            Perturbation::Light(_) => Category::Light,
            Perturbation::Background(_) => Category::Background,
            Perturbation::SensorNoise(_) => Category::SensorNoise,
            Perturbation::Layout(_) => Category::Layout,
        }
    }

    /// The instruction the policy is given: the paraphrase for language perturbations, else `nominal`.
    pub fn instruction<'a>(&'a self, nominal: &'a str) -> &'a str {
        match self {
            Perturbation::Language { instruction } => instruction,
            _ => nominal,
        }
    }

    /// The `agentview` pose: moved for camera perturbations, else `nominal`.
    pub fn agentview_pose(&self, nominal: &CameraPose) -> Result<CameraPose> {
        match self {
            Perturbation::Camera(c) => camera_pose(nominal, c),
            _ => Ok(*nominal),
        }
    }

    /// The arm's initial joints for robot-init perturbations (`None`: keep the init state's).
    pub fn robot_qpos(&self, q_default: &[f64; 7]) -> Result<Option<[f64; 7]>> {
        match self {
            Perturbation::RobotInit(r) => r.qpos(q_default).map(Some),
            _ => Ok(None),
        }
    }

    /// The third-person image as the policy sees it at `frame`: corrupted for sensor noise, else unchanged.
    /// The wrist image is never corrupted (LIBERO-plus touches `agentview_image` only).
    pub fn agentview_image(&self, img: RgbImage, frame: u64) -> Result<RgbImage> {
        match self {
            Perturbation::SensorNoise(n) => n.apply(&img, frame),
            _ => Ok(img),
        }
    }

    /// Errors naming the field when a value is out of its range (e.g. from a hand-edited manifest).
    pub fn validate(&self) -> Result<()> {
        let level = |field, l: u8| camera::check_level(field, l).map(|_| ());
        match self {
            Perturbation::None => Ok(()),
            Perturbation::Camera(c) => c.validate(),
            Perturbation::RobotInit(r) => level("robot_init.level", r.level),
            Perturbation::Language { instruction } if instruction.trim().is_empty() => {
                Err(SimError::Config {
                    field: "language.instruction",
                    message: "empty instruction".into(),
                })
            }
            Perturbation::Language { .. } => Ok(()),
            Perturbation::Light(l) => l.validate(),
            Perturbation::Background(_) => Ok(()),
            Perturbation::SensorNoise(n) if !(1..=10).contains(&n.severity) => {
                Err(SimError::Config {
                    field: "sensor_noise.severity",
                    message: format!("{} is not in 1..=10", n.severity),
                })
            }
            Perturbation::SensorNoise(_) => Ok(()),
            Perturbation::Layout(LayoutPerturb::RegionShift { level: l, .. }) => {
                level("layout.level", *l)
            }
            Perturbation::Layout(LayoutPerturb::Distractor { .. }) => Ok(()),
        }
    }
}

/// `{"category": "none"}` and nothing else: serde lets a unit variant of an internally tagged enum ignore
/// other fields even under `deny_unknown_fields`.
fn no_fields<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<(), D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct NoFields {}
    NoFields::deserialize(d).map(|NoFields {}| ())
}

/// LIBERO-plus's dimensions (plus `none`), in its table order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    /// Nominal.
    None,
    /// Camera viewpoints.
    Camera,
    /// Robot initial states.
    RobotInit,
    /// Language instructions.
    Language,
    /// Light conditions.
    Light,
    /// Background textures.
    Background,
    /// Sensor noise.
    SensorNoise,
    /// Objects layout.
    Layout,
}

impl Category {
    /// The seven perturbed categories, in LIBERO-plus's table order.
    pub const PERTURBED: [Category; 7] = [
        Category::Camera,
        Category::RobotInit,
        Category::Language,
        Category::Light,
        Category::Background,
        Category::SensorNoise,
        Category::Layout,
    ];
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn json_is_tagged_and_round_trips() {
        let ps = vec![
            Perturbation::None,
            Perturbation::Camera(CameraPerturb {
                azimuth_deg: 30.0,
                ..Default::default()
            }),
            Perturbation::RobotInit(RobotInitPerturb { level: 2, seed: 9 }),
            Perturbation::Language {
                instruction: "lift bowl".into(),
            },
            Perturbation::Light(LightPerturb::sample(3, 1).unwrap()),
            Perturbation::Background(BackgroundPerturb {
                table_texture: "a.png".into(),
                wall_texture: "b.png".into(),
            }),
            Perturbation::SensorNoise(SensorNoise {
                kind: NoiseKind::Fog,
                severity: 4,
                seed: 2,
            }),
            Perturbation::Layout(LayoutPerturb::RegionShift { level: 2, seed: 3 }),
            Perturbation::Layout(LayoutPerturb::Distractor {
                object: "stable_hope_objects/ketchup".into(),
                seed: 1,
            }),
        ];
        for p in ps {
            p.validate().unwrap();
            let s = serde_json::to_string(&p).unwrap();
            assert!(s.contains("\"category\""), "{s}");
            let back: Perturbation = serde_json::from_str(&s).unwrap();
            assert_eq!(back, p);
        }
        assert_eq!(
            serde_json::to_string(&Perturbation::None).unwrap(),
            r#"{"category":"none"}"#
        );
    }

    #[test]
    fn accessors_change_only_their_own_channel() {
        let nominal = CameraPose {
            pos: [0.6586, 0.0, 1.6104],
            quat: [0.638, 0.305, 0.305, 0.638],
        };
        let img = RgbImage {
            width: 4,
            height: 3,
            data: (0..36).map(|i| (i * 7) as u8).collect(),
        };
        let all = [
            Perturbation::None,
            Perturbation::Camera(CameraPerturb::sample(2, 1).unwrap()),
            Perturbation::RobotInit(RobotInitPerturb { level: 1, seed: 1 }),
            Perturbation::Language {
                instruction: "lift bowl".into(),
            },
            Perturbation::SensorNoise(SensorNoise {
                kind: NoiseKind::GaussianBlur,
                severity: 3,
                seed: 1,
            }),
        ];
        for p in &all {
            let c = p.category();
            assert_eq!(
                p.instruction("nominal") != "nominal",
                c == Category::Language
            );
            assert_eq!(
                p.agentview_pose(&nominal).unwrap() != nominal,
                c == Category::Camera
            );
            assert_eq!(
                p.robot_qpos(&DEFAULT_QPOS).unwrap().is_some(),
                c == Category::RobotInit
            );
            assert_eq!(
                p.agentview_image(img.clone(), 0).unwrap() != img,
                c == Category::SensorNoise
            );
        }
    }

    #[test]
    fn out_of_range_values_are_rejected() {
        let bad = [
            r#"{"category":"robot_init","level":7,"seed":1}"#,
            r#"{"category":"sensor_noise","kind":"fog","severity":0,"seed":1}"#,
            r#"{"category":"layout","kind":"region_shift","level":0,"seed":1}"#,
            r#"{"category":"language","instruction":"  "}"#,
        ];
        for s in bad {
            let p: Perturbation = serde_json::from_str(s).unwrap();
            assert!(p.validate().is_err(), "{s}");
        }
        assert!(serde_json::from_str::<Perturbation>(r#"{"category":"weather"}"#).is_err());
    }

    /// Regression: a misspelt or stray field (`azimuth` for `azimuth_deg`, a `level` on the nominal scene)
    /// was silently dropped, so a hand-edited manifest ran something other than what it said.
    #[test]
    fn regression_perturbation_refuses_unknown_fields() {
        let bad = [
            (r#"{"category":"none","level":3}"#, "level"),
            (
                r#"{"category":"camera","azimuth":30.0,"elevation_deg":0.0,"distance_scale":1.0,"jitter_z_deg":0.0,"jitter_y_deg":0.0}"#,
                "azimuth",
            ),
            (
                r#"{"category":"robot_init","level":2,"seed":1,"norm":0.2}"#,
                "norm",
            ),
            (
                r#"{"category":"language","instruction":"lift","text":"x"}"#,
                "text",
            ),
            (
                r#"{"category":"light","intensity_scale":1.0,"direction":[0,0,-1],"color":[1,1,1],"cast_shadow":false,"hue":2}"#,
                "hue",
            ),
            (
                r#"{"category":"background","table_texture":"a.png","wall_texture":"b.png","floor_texture":"c.png"}"#,
                "floor_texture",
            ),
            (
                r#"{"category":"sensor_noise","kind":"fog","severity":4,"seed":2,"strength":9}"#,
                "strength",
            ),
            (
                r#"{"category":"layout","kind":"region_shift","level":2,"seed":3,"dx":0.1}"#,
                "dx",
            ),
            (
                r#"{"category":"layout","kind":"distractor","object":"a/b","seed":1,"pose":[0]}"#,
                "pose",
            ),
        ];
        for (json, field) in bad {
            let e = serde_json::from_str::<Perturbation>(json)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("unknown field `{field}`")),
                "{json}: {e}"
            );
        }
        // The nominal scene's only field is its tag.
        assert_eq!(
            serde_json::from_str::<Perturbation>(r#"{"category":"none"}"#).unwrap(),
            Perturbation::None
        );
    }
}
