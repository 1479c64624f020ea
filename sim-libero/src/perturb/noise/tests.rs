#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;

/// A textured test image: smooth gradients, a checkerboard and a bright square (so every corruption has
/// structure to act on).
fn scene(w: usize, h: usize) -> RgbImage {
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let check = if (x / 4 + y / 4) % 2 == 0 { 60 } else { 0 };
            let sq = if (w / 3..w / 2).contains(&x) && (h / 3..h / 2).contains(&y) {
                120
            } else {
                0
            };
            data.push(((x * 90 / w.max(1)) + check + sq).min(255) as u8);
            data.push(((y * 90 / h.max(1)) + check) as u8);
            data.push((40 + check + sq / 2) as u8);
        }
    }
    RgbImage {
        width: w,
        height: h,
        data,
    }
}

fn noise(kind: NoiseKind, severity: u8, seed: u64) -> SensorNoise {
    SensorNoise {
        kind,
        severity,
        seed,
    }
}

#[test]
fn severity_is_monotone_in_mean_abs_difference() {
    let img = scene(64, 64);
    for kind in NoiseKind::ALL {
        let d: Vec<f64> = (1..=10)
            .map(|s| {
                // Average a few seeds: motion blur's angle and the fog map are random per draw.
                (0..4)
                    .map(|seed| {
                        noise(kind, s, seed)
                            .apply(&img, 0)
                            .unwrap()
                            .mean_abs_diff(&img)
                            .unwrap()
                    })
                    .sum::<f64>()
                    / 4.0
            })
            .collect();
        assert!(d[0] > 0.0, "{kind:?}: severity 1 changes nothing");
        for s in 1..10 {
            // LIBERO-plus's tables are not monotone everywhere: zoom severity 7 averages 41 zooms 1.00…1.40
            // (identity weight 1/42) but 8 only 23 zooms 1.00…1.44 (1/24); glass blur drops from 3 shuffle
            // passes at severity 3 to 2 at 4. There (severities 8, and 4–5) allow a dip of 3 % below the running
            // maximum; everywhere else each severity must exceed the one before.
            let quirk = matches!(
                (kind, s + 1),
                (NoiseKind::ZoomBlur, 8) | (NoiseKind::GlassBlur, 4 | 5)
            );
            let floor = if quirk {
                0.97 * d[..s].iter().copied().fold(0.0, f64::max)
            } else {
                d[s - 1]
            };
            assert!(
                d[s] > floor,
                "{kind:?}: severity {} gives {:.3}, below {:.3}: {d:.2?}",
                s + 1,
                d[s],
                floor
            );
        }
        assert!(
            d[9] > d[..9].iter().copied().fold(0.0, f64::max),
            "{kind:?}: severity 10 is not the strongest: {d:.2?}"
        );
    }
}

#[test]
fn tiny_images_do_not_panic() {
    for (w, h) in [(1, 1), (2, 3), (3, 2), (1, 7)] {
        let img = scene(w, h);
        for kind in NoiseKind::ALL {
            for s in 1..=10 {
                let out = noise(kind, s, 1).apply(&img, 3).unwrap();
                assert_eq!((out.width, out.height, out.data.len()), (w, h, w * h * 3));
            }
        }
    }
}

#[test]
fn bad_input_is_an_error() {
    let img = scene(8, 8);
    assert!(noise(NoiseKind::Fog, 0, 1).apply(&img, 0).is_err());
    assert!(noise(NoiseKind::Fog, 11, 1).apply(&img, 0).is_err());
    let bad = RgbImage {
        width: 8,
        height: 8,
        data: vec![0; 10],
    };
    assert!(noise(NoiseKind::Fog, 1, 1).apply(&bad, 0).is_err());
}

#[test]
fn gaussian_keeps_constant_images_and_motion_angle_varies_per_frame() {
    let flat = RgbImage {
        width: 9,
        height: 5,
        data: vec![77; 9 * 5 * 3],
    };
    let out = noise(NoiseKind::GaussianBlur, 10, 0)
        .apply(&flat, 0)
        .unwrap();
    // 77/255·255 truncated may lose one unit to rounding, never more.
    assert!(
        out.data.iter().all(|&v| v == 77 || v == 76),
        "{:?}",
        &out.data[..6]
    );
    let img = scene(32, 32);
    let n = noise(NoiseKind::MotionBlur, 5, 9);
    assert_ne!(n.apply(&img, 0).unwrap(), n.apply(&img, 1).unwrap());
}

#[test]
fn plasma_is_normalised() {
    let mut r = rng::stream(1, 2);
    let m = crate::perturb::noise_fog::plasma_fractal(16, 2.0, &mut r);
    let lo = m.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!((lo, hi), (0.0, 1.0));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn same_seed_same_image(k in 0usize..5, s in 1u8..=10, seed in any::<u64>(), frame in 0u64..1000,
                            w in 1usize..20, h in 1usize..20) {
        let img = scene(w, h);
        let n = noise(NoiseKind::ALL[k], s, seed);
        let a = n.apply(&img, frame).unwrap();
        prop_assert_eq!((a.width, a.height, a.data.len()), (w, h, w * h * 3));
        prop_assert_eq!(a, n.apply(&img, frame).unwrap());
    }
}
