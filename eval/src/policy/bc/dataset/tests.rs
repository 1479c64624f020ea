//! Tests of the demonstration dataset: write, read, resume after a crash, truncation.

#![allow(clippy::unwrap_used)]
use super::*;

fn frame(k: u8, size: usize) -> Frame {
    Frame {
        proprio: [f32::from(k); 8],
        action: [0.5; 7],
        images: vec![k; 2 * size * size * 3],
    }
}

fn episode(task: usize, demo: usize) -> DemoEpisode {
    DemoEpisode {
        suite: "libero_spatial".into(),
        task,
        demo,
        template_init: 25,
        seed: 1,
        instruction: "pick".into(),
        first_frame: 0,
        frames: 0,
    }
}

#[test]
fn write_read_resume_and_truncation() {
    let dir = std::env::temp_dir().join(format!("probeact-demos-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut w = DemoWriter::create(&dir, 4, serde_json::json!({"test": true})).unwrap();
    w.append(episode(0, 0), &[frame(1, 4), frame(2, 4)])
        .unwrap();
    assert!(w.append(episode(0, 1), &[]).is_err());
    assert!(DemoWriter::create(&dir, 4, serde_json::Value::Null).is_err());
    drop(w);
    // A crash mid-episode leaves frames without a line: resume cuts them.
    {
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.join("frames.bin"))
            .unwrap();
        f.write_all(&[7u8; 100]).unwrap();
    }
    let mut w = DemoWriter::resume(&dir).unwrap();
    assert_eq!(w.episodes().len(), 1);
    w.append(episode(1, 0), &[frame(3, 4)]).unwrap();
    drop(w);
    let mut d = DemoDataset::open(&dir).unwrap();
    assert_eq!(d.frame_count(), 3);
    assert_eq!(d.episodes()[1].first_frame, 2);
    assert_eq!(d.episode_frames(0).unwrap(), vec![frame(1, 4), frame(2, 4)]);
    assert_eq!(d.episode_frames(1).unwrap(), vec![frame(3, 4)]);
    assert!(d.episode_frames(2).is_err());
    // A truncated frame file is a format error naming the episode.
    let len = std::fs::metadata(dir.join("frames.bin")).unwrap().len();
    OpenOptions::new()
        .write(true)
        .open(dir.join("frames.bin"))
        .unwrap()
        .set_len(len - 1)
        .unwrap();
    assert!(matches!(
        DemoDataset::open(&dir),
        Err(EvalError::Format { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}
