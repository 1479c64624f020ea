#![allow(clippy::unwrap_used)]

use super::*;
use crate::intervention::CommandKind;
use crate::intervention::TrackRecord;
use nalgebra::{Matrix3, Vector3};
use probeact_cbf::Zone;
use probeact_fsm::Phase;
use probeact_sim_libero::Orientation;
use proptest::prelude::*;

const GREY: Rgb = [50, 60, 70];

fn blank(w: usize, h: usize) -> RgbImage {
    RgbImage {
        width: w,
        height: h,
        data: GREY.repeat(w * h),
    }
}

/// A camera at (0, 0, 1) looking straight down (image right = world +x, image up = world +y).
fn down(size: usize) -> Pinhole {
    Pinhole::new(
        Point3::new(0.0, 0.0, 1.0),
        Matrix3::identity(),
        60.0,
        size,
        size,
        Orientation::Upright,
    )
    .unwrap()
}

fn record() -> StepRecord {
    StepRecord {
        detections: vec![],
        confidences: vec![],
        tracks: vec![],
        phase: Phase::PreGrasp,
        target: None,
        event: None,
        zone_added: None,
        flushed: false,
        gate_on: false,
        zones: vec![],
        command: CommandKind::Passthrough,
        correction: 0.0,
        subtask: 0,
        error: None,
    }
}

#[test]
fn rings_discs_and_crosses_colour_where_they_should() {
    let mut img = blank(40, 40);
    ring(&mut img, 20.0, 20.0, 10.0, 1.0, ZONE);
    // Pixel centres at distance 10 (±0.5) are set; the centre and the far corner are not.
    assert_eq!(
        get(&img, 29, 19),
        Some(ZONE),
        "(29.5, 19.5) is 9.5 from the centre"
    );
    assert_eq!(get(&img, 19, 10), Some(ZONE));
    assert_eq!(get(&img, 20, 20), Some(GREY));
    assert_eq!(get(&img, 0, 0), Some(GREY));
    let n = img.data.chunks(3).filter(|p| *p == ZONE).count();
    // A 1-pixel ring of radius 10 has about 2π·10 ≈ 63 pixels.
    assert!((50..=80).contains(&n), "{n}");
    disc(&mut img, 5.0, 5.0, 2.0, EE);
    assert_eq!(get(&img, 4, 4), Some(EE));
    assert_eq!(get(&img, 8, 8), Some(GREY));
    cross(&mut img, 30.0, 30.0, 2, 1, TRUTH);
    assert_eq!(get(&img, 30, 30), Some(TRUTH));
    assert_eq!(get(&img, 32, 32), Some(TRUTH));
    assert_eq!(get(&img, 28, 32), Some(TRUTH));
    assert_eq!(get(&img, 30, 32), Some(GREY));
}

#[test]
fn drawing_off_the_image_or_with_nan_is_clipped_not_a_panic() {
    let mut img = blank(10, 10);
    let before = img.clone();
    ring(&mut img, -50.0, 5.0, 3.0, 1.0, ZONE);
    disc(&mut img, f64::NAN, 5.0, 3.0, ZONE);
    ring(&mut img, 5.0, 5.0, f64::INFINITY, 1.0, ZONE);
    cross(&mut img, 1e9, -1e9, 3, 1, ZONE);
    text(&mut img, 100, 100, 1, "X", ZONE);
    assert_eq!(img, before);
    // A huge zone around the image covers nothing inside it but its rim.
    ring(&mut img, 5.0, 5.0, 1e4, 1.0, ZONE);
    assert_eq!(img, before);
}

#[test]
fn text_uses_the_report_font_and_draws_bars() {
    let mut img = blank(30, 10);
    text(&mut img, 0, 0, 1, "-|", STRIP_TEXT);
    // '-' is the middle row (y = 3), columns 0..5; '|' is column 2 of the second cell (x = 8), rows 0..7.
    assert!((0..5).all(|x| get(&img, x, 3) == Some(STRIP_TEXT)));
    assert_eq!(get(&img, 0, 2), Some(GREY));
    assert!((0..7).all(|y| get(&img, 8, y) == Some(STRIP_TEXT)));
    assert_eq!(get(&img, 8, 7), Some(GREY));
}

#[test]
fn the_strip_goes_below_the_image_and_keeps_it() {
    let img = blank(20, 16);
    let s = with_strip(&img, 1);
    assert_eq!((s.width, s.height), (20, 16 + strip_height(1)));
    assert_eq!(&s.data[..img.data.len()], &img.data[..]);
    assert_eq!(get(&s, 3, 17), Some(STRIP_BG));
    let mut t = s.clone();
    strip_text(&mut t, 16, 1, &["ABC".into(), "".into(), "Z".into()]);
    assert_eq!(
        &t.data[..img.data.len()],
        &img.data[..],
        "text stays in the strip"
    );
    assert_ne!(t, s);
}

#[test]
fn marks_land_at_their_projections() {
    let cam = down(100);
    let mut img = with_strip(&blank(100, 100), 1);
    let mut r = record();
    // A track at world (0.1, 0, 0): 1 m below the camera, 0.1 m right.
    let f = cam.focal_px();
    r.tracks = vec![
        TrackRecord {
            id: 7,
            position: [0.1, 0.0, 0.0],
            seen: true,
        },
        TrackRecord {
            id: 8,
            position: [0.0, 0.1, 0.0],
            seen: false,
        },
    ];
    r.target = Some(7);
    r.zones = vec![Zone {
        center: Point3::new(-0.1, -0.1, 0.0),
        radius: 0.1,
    }];
    r.detections = vec![[0.0, -0.2, 0.0]];
    let strip_before = img.data[100 * 100 * 3..].to_vec();
    draw_marks(
        &mut img,
        &cam,
        &Marks {
            record: &r,
            truth: &[[0.2, 0.2, 0.0]],
            ee: Some([-0.2, 0.2, 0.0]),
        },
    );
    let at = |p: [f64; 3], du: f64, dv: f64| {
        let [u, v] = cam.project(&Point3::new(p[0], p[1], p[2])).unwrap();
        get(&img, (u + du) as usize, (v + dv) as usize).unwrap()
    };
    assert!((cam.project(&Point3::new(0.1, 0.0, 0.0)).unwrap()[0] - (50.0 + 0.1 * f)).abs() < 1e-9);
    // Track 7: its ring (3.5 px) in green, the target ring (6 px) in yellow; its centre untouched.
    // (Offsets keep the sampled pixel centres within 0.3 px of the drawn radius, away from ring edges.)
    assert_eq!(at([0.1, 0.0, 0.0], -3.5, 0.0), TRACK_SEEN);
    assert_eq!(at([0.1, 0.0, 0.0], -6.0, 0.0), TARGET);
    assert_eq!(at([0.1, 0.0, 0.0], 0.0, 0.0), GREY);
    // Track 8 is coasting: grey ring, no target ring.
    assert_eq!(at([0.0, 0.1, 0.0], -3.5, 0.0), TRACK_COASTING);
    assert_eq!(at([0.0, 0.1, 0.0], 0.0, 6.0), GREY);
    // The zone: a ring at its projected radius f·0.1/1 and a centre dot.
    let rz = cam.radius_px(&Point3::new(-0.1, -0.1, 0.0), 0.1).unwrap();
    assert!((rz - 0.1 * f).abs() < 1e-9);
    assert_eq!(at([-0.1, -0.1, 0.0], -rz, 0.0), ZONE);
    assert_eq!(at([-0.1, -0.1, 0.0], 0.0, 0.0), ZONE);
    assert_eq!(at([-0.1, -0.1, 0.0], -rz / 2.0, 0.0), GREY);
    assert_eq!(at([0.0, -0.2, 0.0], 0.0, 0.0), DETECTION);
    assert_eq!(at([0.2, 0.2, 0.0], 0.0, 0.0), TRUTH);
    assert_eq!(at([-0.2, 0.2, 0.0], 0.0, 0.0), EE);
    assert_eq!(
        get(&img, 99, 50),
        Some(GREY),
        "nothing drawn far from every mark"
    );
    assert_eq!(
        &img.data[100 * 100 * 3..],
        &strip_before[..],
        "the strip is not drawn on"
    );
}

#[test]
fn names_and_strip_lines() {
    assert_eq!(words("SoftEmptyGrasp"), "SOFT EMPTY GRASP");
    assert_eq!(words("push_back"), "PUSH BACK");
    assert_eq!(variant_name(&Phase::PreGrasp), "PRE GRASP");
    assert_eq!(variant_name(&CommandKind::PushBack), "PUSH BACK");
    let ev = probeact_fsm::Event::Placed {
        at: Point3::origin(),
        target_id: 1,
        ee: Point3::origin(),
    };
    assert_eq!(variant_name(&ev), "PLACED");
    let mut r = record();
    r.correction = 0.25;
    r.command = CommandKind::Filtered;
    r.zones = vec![Zone {
        center: Point3::origin(),
        radius: 0.05,
    }];
    let l = strip_lines(12, &r, Some((9, "SOFT EMPTY GRASP".into())), None);
    assert_eq!(
        l,
        vec![
            "STEP 12  PRE GRASP  SUB 0".to_string(),
            "EV SOFT EMPTY GRASP AT 9".to_string(),
            "||A_CBF-A|| 0.250  FILTERED  Z1".to_string(),
        ]
    );
    assert!(strip_lines(3, &r, None, Some("SUCCESS"))[0].starts_with("END 3 SUCCESS"));
    assert_eq!(strip_lines(3, &r, None, None)[1], "EV -");
}

proptest! {
    /// Whatever the chain reports (positions anywhere, NaN, zones of any size), drawing never panics and
    /// never touches the strip.
    #[test]
    fn drawing_any_record_keeps_the_strip(
        pts in proptest::collection::vec(
            (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0), 0..6),
        radius in 1e-3f64..5.0,
        nan in any::<bool>(),
    ) {
        let cam = down(48);
        let mut img = with_strip(&blank(48, 48), 1);
        let strip = img.data[48 * 48 * 3..].to_vec();
        let mut r = record();
        for (i, (x, y, z)) in pts.iter().enumerate() {
            let p = [*x, if nan && i == 0 { f64::NAN } else { *y }, *z];
            r.tracks.push(TrackRecord {
                id: i as u64,
                position: p,
                seen: i % 2 == 0,
            });
            r.detections.push(p);
            r.zones.push(Zone { center: Point3::from(Vector3::new(p[0], p[1], p[2])), radius });
        }
        r.target = Some(0);
        let truth: Vec<[f64; 3]> = r.detections.clone();
        draw_marks(&mut img, &cam, &Marks { record: &r, truth: &truth, ee: r.detections.first().copied() });
        prop_assert_eq!(&img.data[48 * 48 * 3..], &strip[..]);
    }
}
