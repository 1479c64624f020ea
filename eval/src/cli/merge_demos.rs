//! `probeact merge-demos`: joins demonstration datasets (e.g. one per collecting process) into one, so that
//! collection can run as separate processes, one EGL context each, and train as one dataset.
//!
//! The sources must share the image size; a (suite, task, demo) slot present twice is an error (two runs of
//! the same slot are not two demonstrations). The merged header's `meta` lists every source's folder and
//! meta. Episodes are copied in source order, one at a time, so memory stays at one episode.

use std::collections::HashSet;
use std::path::PathBuf;

use clap::Args;

use crate::error::EvalError;
use crate::policy::bc::dataset::{DemoDataset, DemoWriter};

/// Options of `merge-demos`.
#[derive(Debug, Clone, Args)]
pub struct MergeDemosArgs {
    /// Output folder (created; must not hold a dataset).
    #[arg(long)]
    pub out: PathBuf,
    /// Source dataset folders (from `collect-demos`).
    #[arg(required = true, num_args = 1..)]
    pub sources: Vec<PathBuf>,
}

/// Merges; returns (episodes, frames) written.
pub fn run(args: &MergeDemosArgs) -> Result<(usize, u64), EvalError> {
    let mut sources = Vec::with_capacity(args.sources.len());
    for dir in &args.sources {
        sources.push((dir, DemoDataset::open(dir)?));
    }
    let Some((_, first)) = sources.first() else {
        return Err(EvalError::Config {
            field: "sources".into(),
            reason: "no dataset to merge".into(),
        });
    };
    let size = first.header().image_size;
    let mut seen = HashSet::new();
    for (dir, ds) in &sources {
        if ds.header().image_size != size {
            return Err(EvalError::Config {
                field: "sources".into(),
                reason: format!(
                    "{} has {}² images, {} has {size}²",
                    dir.display(),
                    ds.header().image_size,
                    args.sources[0].display()
                ),
            });
        }
        for e in ds.episodes() {
            if !seen.insert((e.suite.clone(), e.task, e.demo)) {
                return Err(EvalError::Config {
                    field: "sources".into(),
                    reason: format!(
                        "{} task {} demo {} is in more than one source (again in {})",
                        e.suite,
                        e.task,
                        e.demo,
                        dir.display()
                    ),
                });
            }
        }
    }
    let meta = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "merged_from": sources.iter().map(|(d, ds)| serde_json::json!({
            "dir": d.display().to_string(),
            "episodes": ds.episodes().len(),
            "meta": ds.header().meta,
        })).collect::<Vec<_>>(),
    });
    let mut out = DemoWriter::create(&args.out, size, meta)?;
    for (_, ds) in &mut sources {
        for i in 0..ds.episodes().len() {
            let frames = ds.episode_frames(i)?;
            out.append(ds.episodes()[i].clone(), &frames)?;
        }
    }
    let frames: u64 = out.episodes().iter().map(|e| e.frames as u64).sum();
    println!(
        "{}: {} episodes, {frames} frames from {} datasets",
        args.out.display(),
        out.episodes().len(),
        sources.len()
    );
    Ok((out.episodes().len(), frames))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::policy::bc::dataset::{DemoEpisode, Frame};

    fn episode(task: usize, demo: usize) -> DemoEpisode {
        DemoEpisode {
            suite: "libero_spatial".into(),
            task,
            demo,
            template_init: 0,
            seed: 1,
            instruction: "pick".into(),
            first_frame: 0,
            frames: 0,
        }
    }

    fn frames(n: usize, tag: u8) -> Vec<Frame> {
        (0..n)
            .map(|i| Frame {
                proprio: [i as f32; 8],
                action: [f32::from(tag); 7],
                images: vec![tag; 2 * 2 * 2 * 3],
            })
            .collect()
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("probeact-merge-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn dataset(dir: &std::path::Path, eps: &[(usize, usize, usize, u8)]) {
        let mut w = DemoWriter::create(dir, 2, serde_json::json!({"src": dir})).unwrap();
        for &(t, d, n, tag) in eps {
            w.append(episode(t, d), &frames(n, tag)).unwrap();
        }
    }

    #[test]
    fn merged_dataset_holds_every_episode_with_its_frames() {
        let tmp = scratch("ok");
        let (a, b, out) = (tmp.join("a"), tmp.join("b"), tmp.join("m"));
        dataset(&a, &[(0, 0, 3, 1), (0, 1, 2, 2)]);
        dataset(&b, &[(1, 0, 4, 3)]);
        let (n, f) = run(&MergeDemosArgs {
            out: out.clone(),
            sources: vec![a, b],
        })
        .unwrap();
        assert_eq!((n, f), (3, 9));
        let mut m = DemoDataset::open(&out).unwrap();
        let tags: Vec<(usize, usize, f32)> = (0..3)
            .map(|i| {
                let e = m.episodes()[i].clone();
                let fr = m.episode_frames(i).unwrap();
                assert_eq!(fr.len(), e.frames);
                (e.task, e.demo, fr[0].action[0])
            })
            .collect();
        assert_eq!(tags, vec![(0, 0, 1.0), (0, 1, 2.0), (1, 0, 3.0)]);
        assert_eq!(m.header().meta["merged_from"].as_array().unwrap().len(), 2);
    }

    #[test]
    fn a_slot_in_two_sources_is_an_error_and_writes_nothing() {
        let tmp = scratch("dup");
        let (a, b, out) = (tmp.join("a"), tmp.join("b"), tmp.join("m"));
        dataset(&a, &[(0, 0, 3, 1)]);
        dataset(&b, &[(0, 0, 2, 2)]);
        let e = run(&MergeDemosArgs {
            out: out.clone(),
            sources: vec![a, b],
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("task 0 demo 0"), "{e}");
        assert!(!out.exists());
    }
}
