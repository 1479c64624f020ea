#![allow(clippy::unwrap_used)]
use super::*;

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("probeact-mp4-{}-{name}", std::process::id()))
}

/// A gradient with a white 8 × 8 square at column `4 + 6t`: frames differ where a reader would see motion.
fn frame(w: usize, h: usize, t: usize) -> RgbImage {
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let sq = (4 + 6 * t..12 + 6 * t).contains(&x) && (8..16).contains(&y);
            if sq {
                data.extend([255, 255, 255]);
            } else {
                data.extend([(x * 200 / w) as u8 + 20, (y * 200 / h) as u8 + 20, 90]);
            }
        }
    }
    RgbImage {
        width: w,
        height: h,
        data,
    }
}

/// Mean absolute error per channel value between `img` and the top-left `img`-sized part of a decoded frame.
fn mae(img: &RgbImage, coded_w: usize, f: &[u8]) -> f64 {
    let mut s = 0.0;
    for y in 0..img.height {
        for x in 0..img.width {
            for c in 0..3 {
                let a = img.data[(y * img.width + x) * 3 + c];
                let b = f[(y * coded_w + x) * 3 + c];
                s += f64::from(a.abs_diff(b));
            }
        }
    }
    s / img.data.len() as f64
}

#[test]
fn frames_decode_back_with_their_count_durations_key_frames_and_pixels() {
    // An odd height (as the 256 × 285 video): padded to an even 64 × 48.
    let (w, h) = (64, 47);
    let p = tmp("roundtrip.mp4");
    let mut m = Mp4Writer::create(&p, w, h, 5).unwrap();
    let imgs: Vec<_> = (0..6).map(|t| frame(w, h, t)).collect();
    for i in &imgs[..5] {
        m.push(i).unwrap();
    }
    m.push_delayed(&imgs[5], 200).unwrap();
    assert_eq!(m.frames(), 6);
    assert_eq!(m.finish().unwrap(), 6);
    let d = decode(&p).unwrap();
    let _ = std::fs::remove_file(&p);
    assert_eq!((d.width, d.height), (64, 48));
    assert_eq!(d.durations, vec![5, 5, 5, 5, 5, 200]);
    assert!(d.keys[0], "the first frame is a key frame");
    assert_eq!(d.frames.len(), 6);
    for (k, f) in d.frames.iter().enumerate() {
        // Lossy but close to its own frame (values 0..255; the white square moves 6 px a frame), and
        // farther from the next one: frames are neither dropped nor reordered.
        let own = mae(&imgs[k], d.width, f);
        assert!(own < 4.0, "frame {k}: mean abs error {own}");
        let other = mae(&imgs[(k + 1) % 6], d.width, f);
        assert!(other > own + 2.0, "frame {k}: {own} vs the next {other}");
        // The padded row repeats the last one.
        let last = &f[(h - 1) * d.width * 3..][..w * 3];
        let pad = &f[h * d.width * 3..][..w * 3];
        let diff = last
            .iter()
            .zip(pad)
            .map(|(a, b)| u32::from(a.abs_diff(*b)))
            .sum::<u32>();
        assert!(
            f64::from(diff) / (w * 3) as f64 <= 3.0,
            "frame {k}: pad row differs by {diff}"
        );
    }
}

#[test]
fn a_long_video_gets_periodic_key_frames() {
    let p = tmp("keys.mp4");
    let mut m = Mp4Writer::create(&p, 32, 32, 5).unwrap();
    let n = KEY_EVERY as usize + 5;
    for t in 0..n {
        m.push(&frame(32, 32, t % 4)).unwrap();
    }
    m.finish().unwrap();
    let d = decode(&p).unwrap();
    let _ = std::fs::remove_file(&p);
    assert_eq!(d.frames.len(), n);
    let keys: Vec<usize> = (0..n).filter(|k| d.keys[*k]).collect();
    assert!(keys.len() >= 2 && keys[0] == 0, "key frames at {keys:?}");
    assert!(keys[1] <= KEY_EVERY as usize, "key frames at {keys:?}");
}

#[test]
fn bad_sizes_durations_and_frames_are_errors_and_nothing_is_written_without_frames() {
    let p = tmp("bad.mp4");
    assert!(matches!(
        Mp4Writer::create(&p, 0, 10, 5),
        Err(EvalError::Config { .. })
    ));
    // Below one macroblock OpenH264 refuses to encode: refused here, by name.
    let e = Mp4Writer::create(&p, 10, 16, 5).unwrap_err();
    assert!(e.to_string().contains("mp4 size"), "{e}");
    assert!(Mp4Writer::create(&p, 16, 3000, 5).is_err());
    assert!(Mp4Writer::create(&p, 16, 16, 0).is_err());
    let mut m = Mp4Writer::create(&p, 16, 16, 5).unwrap();
    assert!(matches!(
        m.push(&frame(16, 15, 0)),
        Err(EvalError::Shape { .. })
    ));
    let mut short = frame(16, 16, 0);
    short.data.pop();
    assert!(m.push(&short).is_err());
    assert_eq!(m.frames(), 0);
    let e = m.finish().unwrap_err();
    assert!(e.to_string().contains("no frames"), "{e}");
    assert!(!p.exists());
    // A discarded video leaves no file.
    let mut m = Mp4Writer::create(&p, 16, 16, 5).unwrap();
    m.push(&frame(16, 16, 0)).unwrap();
    m.discard();
    assert!(!p.exists());
    // Not an MP4: a clear error naming the file.
    std::fs::write(&p, b"GIF89a not a movie").unwrap();
    let e = decode(&p).unwrap_err();
    let _ = std::fs::remove_file(&p);
    assert!(e.to_string().contains("bad.mp4"), "{e}");
    assert!(decode(&tmp("missing.mp4")).is_err());
}
