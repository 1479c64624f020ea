#![allow(clippy::unwrap_used)]

use super::camera::Pinhole;
use super::setup::target;
use super::*;
use clap::Parser;
use mujoco_rs::prelude::*;
use nalgebra::Point3;
use probeact_sim_libero::perturb::Perturbation;
use probeact_sim_libero::{RgbImage, Suite};

/// Three flat-coloured spheres seen by an oblique `agentview` camera (headlight ambient only, so every
/// sphere pixel is its pure colour; no multisampling, so none is blended with the black background).
const MARKERS: &str = r#"
<mujoco>
  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/>
    <quality offsamples="0"/>
  </visual>
  <worldbody>
    <camera name="agentview" pos="0.6 -0.4 0.9" xyaxes="0.5547 0.8321 0 -0.6494 0.4329 0.6253" fovy="45"/>
    <camera name="robot0_eye_in_hand" pos="0 0 2"/>
    <geom type="sphere" size="0.03" pos="0.12 0.05 0.1" rgba="1 0 0 1" group="1"/>
    <geom type="sphere" size="0.03" pos="-0.15 0.1 0.0" rgba="0 1 0 1" group="1"/>
    <geom type="sphere" size="0.03" pos="0.0 -0.18 0.05" rgba="0 0 1 1" group="1"/>
  </worldbody>
</mujoco>
"#;

/// Centroid (continuous pixel coordinates) of the pixels whose channel `c` dominates.
fn centroid(img: &RgbImage, c: usize) -> Option<[f64; 2]> {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for y in 0..img.height {
        for x in 0..img.width {
            let p = overlay::get(img, x, y)?;
            let others = (0..3).filter(|k| *k != c).map(|k| p[k]).max()?;
            if p[c] > 100 && others < 40 {
                sx += x as f64 + 0.5;
                sy += y as f64 + 0.5;
                n += 1;
            }
        }
    }
    (n > 4).then(|| [sx / n as f64, sy / n as f64])
}

#[test]
fn world_points_project_to_where_mujoco_renders_them_in_both_orientations() {
    let model = MjModel::from_xml_string(MARKERS).unwrap();
    for orientation in [Orientation::Upright, Orientation::OpenVlaOft] {
        let mut cams = probeact_sim_libero::Cameras::new(
            &model,
            CameraConfig {
                size: 128,
                orientation,
                preset: Preset::Fast,
            },
        )
        .unwrap();
        let mut data = MjData::try_new(Box::new(model.clone())).unwrap();
        data.forward();
        let img = cams.render(&mut data).unwrap().agentview;
        let cam = Pinhole::of_camera(&data, CAMERA, 128, 128, orientation).unwrap();
        let markers = [
            (0, Point3::new(0.12, 0.05, 0.1)),
            (1, Point3::new(-0.15, 0.1, 0.0)),
            (2, Point3::new(0.0, -0.18, 0.05)),
        ];
        for (c, p) in markers {
            let seen = centroid(&img, c).expect("the marker is in view");
            let [u, v] = cam.project(&p).unwrap();
            eprintln!(
                "{orientation:?} marker {c}: |du| {:.3} |dv| {:.3} px",
                (seen[0] - u).abs(),
                (seen[1] - v).abs()
            );
            // A sphere's image centroid sits within a fraction of a pixel of its centre's projection.
            assert!(
                (seen[0] - u).abs() < 0.5 && (seen[1] - v).abs() < 0.5,
                "{orientation:?} marker {c}: rendered at {seen:?}, projected to [{u}, {v}]"
            );
        }
        // The markers sit away from the image's centre lines, so a mirrored or flipped projection would miss.
        let off = |k: usize| {
            markers
                .iter()
                .map(|(_, p)| {
                    let q = cam.project(p).unwrap();
                    (q[k] - (128.0 - q[k])).abs()
                })
                .fold(0.0, f64::max)
        };
        assert!(off(0) > 10.0 && off(1) > 10.0, "{} {}", off(0), off(1));
    }
}

#[test]
fn a_missing_camera_is_an_error_naming_it() {
    let model = MjModel::from_xml_string(MARKERS).unwrap();
    let mut data = MjData::try_new(Box::new(model)).unwrap();
    data.forward();
    let e = Pinhole::of_camera(&data, "frontview", 64, 64, Orientation::Upright).unwrap_err();
    assert!(e.to_string().contains("frontview"), "{e}");
}

#[derive(Debug, Parser)]
struct Wrap {
    #[command(flatten)]
    video: VideoArgs,
}

fn args(extra: &[&str]) -> Result<VideoArgs, clap::Error> {
    let mut v = vec!["video", "--out", "x.gif"];
    v.extend_from_slice(extra);
    Wrap::try_parse_from(v).map(|w| w.video)
}

#[test]
fn the_episode_comes_from_flags_json_a_file_or_a_manifest() {
    let t = target(&args(&["--task", "3", "--init", "7"]).unwrap()).unwrap();
    assert_eq!(
        (t.suite, t.task.as_str(), t.spec.init),
        (Suite::Spatial, "3", 7)
    );
    assert_eq!(t.perturbation, Perturbation::None);
    let cam = r#"{"category": "camera", "azimuth_deg": 20, "elevation_deg": 0, "distance_scale": 1,
        "jitter_z_deg": 0, "jitter_y_deg": 0}"#;
    let t = target(&args(&["--perturbation", cam]).unwrap()).unwrap();
    assert_eq!(t.spec.category, "camera");
    assert!(matches!(t.perturbation, Perturbation::Camera(c) if c.azimuth_deg == 20.0));
    let e = target(&args(&["--perturbation", "{\"category\": \"warp\"}"]).unwrap()).unwrap_err();
    assert!(e.to_string().contains("--perturbation"), "{e}");
    let f = std::env::temp_dir().join(format!("probeact-video-p-{}.json", std::process::id()));
    std::fs::write(&f, r#"{"category": "none"}"#).unwrap();
    let at = format!("@{}", f.display());
    let t = target(&args(&["--perturbation", &at]).unwrap()).unwrap();
    let _ = std::fs::remove_file(&f);
    assert_eq!(t.perturbation, Perturbation::None);
    let e = target(&args(&["--perturbation", &at]).unwrap()).unwrap_err();
    assert!(matches!(e, EvalError::Io { .. }), "{e}");
    // A manifest episode needs both flags and excludes --perturbation.
    assert!(args(&["--manifest", "m.json"]).is_err());
    assert!(args(&["--episode", "1"]).is_err());
    assert!(args(&[
        "--manifest",
        "m.json",
        "--episode",
        "1",
        "--perturbation",
        "{}"
    ])
    .is_err());
    assert!(args(&["--oracle", "--probe", "p.safetensors"]).is_err());
}

#[test]
fn bad_options_are_errors_before_anything_runs() {
    let e = run(&args(&["--every", "0"]).unwrap()).unwrap_err();
    assert!(e.to_string().contains("--every"), "{e}");
    let e = run(&args(&["--arm", "neither"]).unwrap()).unwrap_err();
    assert!(e.to_string().contains("--arm"), "{e}");
    let out = |name: &str, extra: &[&str]| VideoArgs {
        out: Some(name.into()),
        ..args(extra).unwrap()
    };
    let e = run(&out("x.avi", &[])).unwrap_err();
    assert!(
        e.to_string().contains("--out") && e.to_string().contains(".mp4"),
        "{e}"
    );
    let e = run(&out("x.mp4", &["--size", "8"])).unwrap_err();
    assert!(e.to_string().contains("--size"), "{e}");
    let e = run(&args(&[
        "--policy",
        "bc",
        "--weights",
        "/nonexistent.safetensors",
        "--oracle",
    ])
    .unwrap())
    .unwrap_err();
    assert!(e.to_string().contains("--weights"), "{e}");
    let e =
        run(&args(&["--policy", "expert", "--expert-grasp-offset", "0.1,0"]).unwrap()).unwrap_err();
    assert!(e.to_string().contains("--expert-grasp-offset"), "{e}");
    // Neither a video nor a recording: nothing to write.
    let e = run(&VideoArgs {
        out: None,
        ..args(&[]).unwrap()
    })
    .unwrap_err();
    assert!(e.to_string().contains("--rerun"), "{e}");
    assert!(Wrap::try_parse_from(["video"]).is_err());
    let only = Wrap::try_parse_from(["video", "--rerun", "ep.rrd"])
        .unwrap()
        .video;
    assert_eq!((only.out, only.rerun), (None, Some("ep.rrd".into())));
}

/// A binary without the `rerun` feature refuses `--rerun` before anything runs, saying how to build it.
#[cfg(not(feature = "rerun"))]
#[test]
fn without_the_feature_rerun_is_refused_with_the_build_command() {
    let dir = std::env::temp_dir().join(format!("probeact-no-rerun-{}", std::process::id()));
    let path = dir.join("ep.rrd");
    let e = run(&args(&["--rerun", path.to_str().unwrap()]).unwrap()).unwrap_err();
    assert!(e.to_string().contains("--features rerun"), "{e}");
    assert!(!dir.exists(), "nothing was written");
}
