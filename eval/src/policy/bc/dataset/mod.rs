//! The demonstration dataset: a folder written episode by episode, readable while it grows.
//!
//! * `demos.json`: the [`DemoHeader`] (format, version, image size, what collected it), written once.
//! * `frames.bin`: fixed-size frame records, episode after episode: proprio `8 × f32`, action `7 × f32`
//!   (little-endian), then the agentview and hand-camera images, `size² × 3` bytes each (u8 RGB, row-major, the
//!   orientation the policy sees). A record is `60 + 6·size²` bytes (98,364 at 128²).
//! * `episodes.jsonl`: one [`DemoEpisode`] per line, appended only after the episode's frames are flushed, so
//!   a line always names complete frames. An interrupted collection resumes with [`DemoWriter::resume`],
//!   which cuts `frames.bin` back to the last complete episode.
//!
//! The observation of a frame is the one the expert acted on; its action is what the expert returned.

use super::config::{ACTION_DIM, CAMERAS, PROPRIO_DIM};
use crate::error::{EvalError, Found};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Value of [`DemoHeader::format`].
pub const DEMO_FORMAT: &str = "probeact-demos";
/// The version this build writes and reads.
pub const DEMO_VERSION: u32 = 1;

/// The dataset header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoHeader {
    /// Always [`DEMO_FORMAT`].
    pub format: String,
    /// [`DEMO_VERSION`].
    pub version: u32,
    /// Side of the square images, pixels.
    pub image_size: usize,
    /// Free-form provenance (command line, seeds, split, expert config).
    #[serde(default)]
    pub meta: serde_json::Value,
}

/// One demonstration episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoEpisode {
    /// Suite name.
    pub suite: String,
    /// Task index.
    pub task: usize,
    /// Demonstration index within the task.
    pub demo: usize,
    /// The init state the layout was drawn around (a demonstration template).
    pub template_init: usize,
    /// Seed of the fixture placement and the layout draw.
    pub seed: u64,
    /// The instruction the expert was given.
    pub instruction: String,
    /// Index of the episode's first frame in `frames.bin`.
    pub first_frame: u64,
    /// Frames (= expert actions until success).
    pub frames: usize,
}

/// One frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// OpenVLA-OFT's 8-D state.
    pub proprio: [f32; PROPRIO_DIM],
    /// The expert's action (gripper −1 open / +1 close).
    pub action: [f32; ACTION_DIM],
    /// Agentview then hand camera, `2 × size² × 3` bytes.
    pub images: Vec<u8>,
}

/// Bytes of one frame record.
pub fn record_bytes(image_size: usize) -> usize {
    4 * (PROPRIO_DIM + ACTION_DIM) + CAMERAS * image_size * image_size * 3
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> EvalError + '_ {
    move |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn format_err(path: &Path, reason: String) -> EvalError {
    EvalError::Format {
        path: path.to_path_buf(),
        reason,
    }
}

fn read_header(dir: &Path) -> Result<DemoHeader, EvalError> {
    let p = dir.join("demos.json");
    let text = std::fs::read_to_string(&p).map_err(io(&p))?;
    let h: DemoHeader = serde_json::from_str(&text).map_err(|e| format_err(&p, e.to_string()))?;
    if h.format != DEMO_FORMAT || h.version != DEMO_VERSION || h.image_size == 0 {
        return Err(format_err(
            &p,
            format!(
                "format {} version {} size {}; this build reads {DEMO_FORMAT} {DEMO_VERSION}",
                h.format, h.version, h.image_size
            ),
        ));
    }
    Ok(h)
}

fn read_episodes(dir: &Path) -> Result<Vec<DemoEpisode>, EvalError> {
    let p = dir.join("episodes.jsonl");
    let f = match File::open(&p) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(&p)(e)),
    };
    let mut out: Vec<DemoEpisode> = Vec::new();
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.map_err(io(&p))?;
        if line.trim().is_empty() {
            continue;
        }
        let e: DemoEpisode = serde_json::from_str(&line)
            .map_err(|e| format_err(&p, format!("line {}: {e}", i + 1)))?;
        let expected = out.last().map_or(0, |l| l.first_frame + l.frames as u64);
        if e.first_frame != expected || e.frames == 0 {
            return Err(format_err(
                &p,
                format!(
                    "line {}: episode starts at frame {} with {} frames, expected start {expected}",
                    i + 1,
                    e.first_frame,
                    e.frames
                ),
            ));
        }
        out.push(e);
    }
    Ok(out)
}

/// Appends episodes to a dataset folder.
#[derive(Debug)]
pub struct DemoWriter {
    dir: PathBuf,
    header: DemoHeader,
    frames: File,
    episodes: File,
    next_frame: u64,
    done: Vec<DemoEpisode>,
}

impl DemoWriter {
    /// Creates a new dataset in `dir` (created if needed; an error if it already holds one).
    pub fn create(
        dir: impl AsRef<Path>,
        image_size: usize,
        meta: serde_json::Value,
    ) -> Result<Self, EvalError> {
        let dir = dir.as_ref().to_path_buf();
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let hp = dir.join("demos.json");
        if hp.exists() {
            return Err(EvalError::Config {
                field: "out".into(),
                reason: format!(
                    "{} already holds a dataset (use --resume to add to it)",
                    dir.display()
                ),
            });
        }
        let header = DemoHeader {
            format: DEMO_FORMAT.into(),
            version: DEMO_VERSION,
            image_size,
            meta,
        };
        let json =
            serde_json::to_string_pretty(&header).map_err(|e| format_err(&hp, e.to_string()))?;
        std::fs::write(&hp, json).map_err(io(&hp))?;
        Self::resume(dir)
    }

    /// Opens an existing dataset for appending, cutting frames past the last complete episode.
    pub fn resume(dir: impl AsRef<Path>) -> Result<Self, EvalError> {
        let dir = dir.as_ref().to_path_buf();
        let header = read_header(&dir)?;
        let done = read_episodes(&dir)?;
        let next_frame = done.last().map_or(0, |e| e.first_frame + e.frames as u64);
        let fp = dir.join("frames.bin");
        let frames = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&fp)
            .map_err(io(&fp))?;
        let want = next_frame * record_bytes(header.image_size) as u64;
        let have = frames.metadata().map_err(io(&fp))?.len();
        if have < want {
            return Err(format_err(
                &fp,
                format!("{have} bytes, the episode list needs {want}"),
            ));
        }
        frames.set_len(want).map_err(io(&fp))?;
        let ep = dir.join("episodes.jsonl");
        let episodes = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&ep)
            .map_err(io(&ep))?;
        let mut w = Self {
            dir,
            header,
            frames,
            episodes,
            next_frame,
            done,
        };
        w.frames.seek(SeekFrom::End(0)).map_err(io(&fp))?;
        Ok(w)
    }

    /// Episodes already in the dataset.
    pub fn episodes(&self) -> &[DemoEpisode] {
        &self.done
    }

    /// The header.
    pub fn header(&self) -> &DemoHeader {
        &self.header
    }

    /// Appends one episode (`first_frame` and `frames` of `episode` are filled in here).
    pub fn append(&mut self, mut episode: DemoEpisode, frames: &[Frame]) -> Result<(), EvalError> {
        let fp = self.dir.join("frames.bin");
        let img = CAMERAS * self.header.image_size * self.header.image_size * 3;
        if frames.is_empty() {
            return Err(EvalError::Shape {
                what: "demo episode".into(),
                expected: "at least one frame".into(),
                got: Found::Count(0),
            });
        }
        let mut buf = Vec::with_capacity(frames.len() * record_bytes(self.header.image_size));
        for (i, f) in frames.iter().enumerate() {
            if f.images.len() != img {
                return Err(EvalError::Shape {
                    what: format!("frame {i} images"),
                    expected: format!("{img} bytes"),
                    got: Found::Count(f.images.len()),
                });
            }
            for v in f.proprio.iter().chain(&f.action) {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            buf.extend_from_slice(&f.images);
        }
        self.frames.write_all(&buf).map_err(io(&fp))?;
        self.frames.flush().map_err(io(&fp))?;
        episode.first_frame = self.next_frame;
        episode.frames = frames.len();
        let ep = self.dir.join("episodes.jsonl");
        let line = serde_json::to_string(&episode).map_err(|e| format_err(&ep, e.to_string()))?;
        writeln!(self.episodes, "{line}").map_err(io(&ep))?;
        self.episodes.flush().map_err(io(&ep))?;
        self.next_frame += frames.len() as u64;
        self.done.push(episode);
        Ok(())
    }
}

/// A dataset opened for reading.
#[derive(Debug)]
pub struct DemoDataset {
    dir: PathBuf,
    header: DemoHeader,
    episodes: Vec<DemoEpisode>,
    file: File,
}

impl DemoDataset {
    /// Opens `dir`, checking that `frames.bin` holds every listed episode.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self, EvalError> {
        let dir = dir.as_ref().to_path_buf();
        let header = read_header(&dir)?;
        let episodes = read_episodes(&dir)?;
        let fp = dir.join("frames.bin");
        let file = File::open(&fp).map_err(io(&fp))?;
        let have = file.metadata().map_err(io(&fp))?.len();
        let rec = record_bytes(header.image_size) as u64;
        if let Some(e) = episodes
            .iter()
            .find(|e| (e.first_frame + e.frames as u64) * rec > have)
        {
            return Err(format_err(
                &fp,
                format!(
                    "{have} bytes end inside episode task {} demo {}",
                    e.task, e.demo
                ),
            ));
        }
        Ok(Self {
            dir,
            header,
            episodes,
            file,
        })
    }

    /// The header.
    pub fn header(&self) -> &DemoHeader {
        &self.header
    }

    /// The episodes.
    pub fn episodes(&self) -> &[DemoEpisode] {
        &self.episodes
    }

    /// Frames in all episodes.
    pub fn frame_count(&self) -> u64 {
        self.episodes.iter().map(|e| e.frames as u64).sum()
    }

    /// The frames of episode `index`, read from disk.
    pub fn episode_frames(&mut self, index: usize) -> Result<Vec<Frame>, EvalError> {
        let fp = self.dir.join("frames.bin");
        let e = self.episodes.get(index).ok_or_else(|| EvalError::Config {
            field: "episode".into(),
            reason: format!("{index} ≥ {} episodes", self.episodes.len()),
        })?;
        let rec = record_bytes(self.header.image_size);
        let mut buf = vec![0u8; rec * e.frames];
        self.file
            .seek(SeekFrom::Start(e.first_frame * rec as u64))
            .map_err(io(&fp))?;
        self.file.read_exact(&mut buf).map_err(io(&fp))?;
        let f32s = |b: &[u8]| -> Vec<f32> {
            b.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let mut out = Vec::with_capacity(e.frames);
        for (i, r) in buf.chunks_exact(rec).enumerate() {
            let nums = f32s(&r[..4 * (PROPRIO_DIM + ACTION_DIM)]);
            if let Some(k) = nums.iter().position(|v| !v.is_finite()) {
                return Err(format_err(
                    &fp,
                    format!(
                        "non-finite value {k} in frame {} (episode {index})",
                        e.first_frame + i as u64
                    ),
                ));
            }
            out.push(Frame {
                proprio: std::array::from_fn(|k| nums[k]),
                action: std::array::from_fn(|k| nums[PROPRIO_DIM + k]),
                images: r[4 * (PROPRIO_DIM + ACTION_DIM)..].to_vec(),
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
