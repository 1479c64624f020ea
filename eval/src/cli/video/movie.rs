//! An MP4 (H.264) written frame by frame: Cisco's OpenH264 (the `openh264` crate, compiled from source) encodes,
//! the `mp4` crate writes the container. Constrained Baseline profile, BT.601 limited range (what the crate's
//! RGB → YUV conversion computes, signalled in the stream so players convert back the same way), a key frame
//! every [`KEY_EVERY`] frames for seeking. Each frame keeps its own duration (the GIF's delays, in hundredths
//! of a second: the track's timescale is 100), so the held last frame lasts as long as in the GIF.
//!
//! 4:2:0 needs even sizes: an odd width or height is padded by repeating the last column or row (the strip
//! under a 256² image makes 285 rows, so 286 are encoded). The file is built in memory and written atomically
//! by [`Mp4Writer::finish`]; [`Mp4Writer::discard`] drops a video nobody wants (`eval --videos` keeps failures).

use std::io::Cursor;
use std::path::{Path, PathBuf};

use openh264::encoder::{
    BitRate, Encoder, EncoderConfig, FrameRate, FrameType, IntraFramePeriod, Profile, VuiConfig,
};
use openh264::formats::{RgbSliceU8, YUVBuffer};
use openh264::OpenH264API;
use probeact_sim_libero::RgbImage;

use crate::error::{EvalError, Found};

/// A key frame every this many frames (5 s at 20 Hz).
pub const KEY_EVERY: u32 = 100;
/// Track timescale: ticks per second (hundredths, as GIF delays).
const TIMESCALE: u32 = 100;
/// Target bits per pixel per frame (≈ 1.2 Mbit/s for 256 × 286 at 20 Hz): thin overlay lines and the 5 × 7
/// strip text stay legible.
const BITS_PER_PIXEL: f64 = 0.8;

/// One encoded frame (AVCC: each NAL unit after its 4-byte big-endian length).
struct Sample {
    bytes: Vec<u8>,
    key: bool,
    duration: u32,
}

/// An MP4 being encoded (kept in memory until [`finish`](Self::finish)).
pub struct Mp4Writer {
    encoder: Encoder,
    path: PathBuf,
    width: usize,
    height: usize,
    /// The encoded (even) size.
    coded: (usize, usize),
    delay_cs: u16,
    padded: Vec<u8>,
    yuv: YUVBuffer,
    sps: Option<Vec<u8>>,
    pps: Option<Vec<u8>>,
    samples: Vec<Sample>,
}

impl std::fmt::Debug for Mp4Writer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mp4Writer")
            .field("path", &self.path)
            .field("size", &(self.width, self.height))
            .field("frames", &self.samples.len())
            .finish_non_exhaustive()
    }
}

fn h264(path: &Path, what: &str, e: impl std::fmt::Display) -> EvalError {
    EvalError::Format {
        path: path.to_path_buf(),
        reason: format!("H.264 {what}: {e}"),
    }
}

fn mux(path: &Path, e: mp4::Error) -> EvalError {
    EvalError::Format {
        path: path.to_path_buf(),
        reason: format!("MP4 container: {e}"),
    }
}

/// Splits an Annex-B stream (`00 00 01` / `00 00 00 01` start codes) into NAL units without their start codes.
fn nal_units(stream: &[u8]) -> Vec<&[u8]> {
    openh264::nal_units(stream)
        .map(|n| {
            let skip = n.iter().take_while(|b| **b == 0).count() + 1;
            &n[skip.min(n.len())..]
        })
        .filter(|n| !n.is_empty())
        .collect()
}

impl Mp4Writer {
    /// Creates the writer for `path` (nothing is written before [`finish`](Self::finish)) for frames of
    /// `width × height` pixels shown `delay_cs` hundredths of a second each.
    ///
    /// # Errors
    /// [`EvalError::Config`] for a size outside 16..=2160 (one macroblock to OpenH264's limit) or a zero delay;
    /// [`EvalError::Format`] if the encoder cannot be set up.
    pub fn create(
        path: &Path,
        width: usize,
        height: usize,
        delay_cs: u16,
    ) -> Result<Self, EvalError> {
        let cfg = |field: &str, reason: String| EvalError::Config {
            field: field.into(),
            reason,
        };
        if !(16..=2160).contains(&width) || !(16..=2160).contains(&height) {
            return Err(cfg(
                "mp4 size",
                format!("{width}×{height} not in 16..=2160"),
            ));
        }
        if delay_cs == 0 {
            return Err(cfg("mp4 frame duration", "0 hundredths of a second".into()));
        }
        let coded = (width + width % 2, height + height % 2);
        let fps = f32::from(u8::try_from(TIMESCALE).unwrap_or(100)) / f32::from(delay_cs);
        let bps = (BITS_PER_PIXEL * (coded.0 * coded.1) as f64 * f64::from(fps)).round() as u32;
        let config = EncoderConfig::new()
            .profile(Profile::Baseline)
            .vui(VuiConfig::bt601())
            .bitrate(BitRate::from_bps(bps.max(100_000)))
            .max_frame_rate(FrameRate::from_hz(fps))
            .skip_frames(false)
            .intra_frame_period(IntraFramePeriod::from_num_frames(KEY_EVERY))
            .num_threads(1);
        let encoder = Encoder::with_api_config(OpenH264API::from_source(), config)
            .map_err(|e| h264(path, "encoder set-up", e))?;
        Ok(Self {
            encoder,
            path: path.to_path_buf(),
            width,
            height,
            coded,
            delay_cs,
            padded: vec![0; coded.0 * coded.1 * 3],
            yuv: YUVBuffer::new(coded.0, coded.1),
            sps: None,
            pps: None,
            samples: Vec::new(),
        })
    }

    /// Appends a frame shown for the writer's duration.
    ///
    /// # Errors
    /// As [`push_delayed`](Self::push_delayed).
    pub fn push(&mut self, img: &RgbImage) -> Result<(), EvalError> {
        self.push_delayed(img, self.delay_cs)
    }

    /// Appends a frame shown for `delay_cs` hundredths of a second (0 is taken as the writer's duration).
    ///
    /// # Errors
    /// [`EvalError::Shape`] if `img` is not the writer's size; [`EvalError::Format`] if the encoder fails.
    pub fn push_delayed(&mut self, img: &RgbImage, delay_cs: u16) -> Result<(), EvalError> {
        if (img.width, img.height) != (self.width, self.height)
            || img.data.len() != img.width * img.height * 3
        {
            return Err(EvalError::Shape {
                what: format!(
                    "MP4 frame {} of {}",
                    self.samples.len(),
                    self.path.display()
                ),
                expected: format!("{}×{}×3 bytes", self.width, self.height),
                got: Found::Image {
                    width: img.width,
                    height: img.height,
                    bytes: Some(img.data.len()),
                },
            });
        }
        let (cw, ch) = self.coded;
        let row = self.width * 3;
        for y in 0..ch {
            let src = &img.data[y.min(self.height - 1) * row..][..row];
            let dst = &mut self.padded[y * cw * 3..][..cw * 3];
            dst[..row].copy_from_slice(src);
            if cw > self.width {
                dst[row..].copy_from_slice(&src[row - 3..]);
            }
        }
        self.yuv.read_rgb8(RgbSliceU8::new(&self.padded, (cw, ch)));
        let duration = u32::from(if delay_cs == 0 {
            self.delay_cs
        } else {
            delay_cs
        });
        let path = self.path.clone();
        let stream = self
            .encoder
            .encode(&self.yuv)
            .map_err(|e| h264(&path, "encoding", e))?;
        let key = matches!(stream.frame_type(), FrameType::IDR | FrameType::I);
        let skipped = matches!(stream.frame_type(), FrameType::Skip);
        let annex_b = stream.to_vec();
        let mut bytes = Vec::with_capacity(annex_b.len() + 16);
        for nal in nal_units(&annex_b) {
            match nal[0] & 0x1f {
                // Parameter sets go into the container's avcC box, not the samples.
                7 => self.sps = self.sps.take().or_else(|| Some(nal.to_vec())),
                8 => self.pps = self.pps.take().or_else(|| Some(nal.to_vec())),
                _ => {
                    let len = u32::try_from(nal.len())
                        .map_err(|_| h264(&path, "encoding", "a NAL unit over 4 GiB"))?;
                    bytes.extend_from_slice(&len.to_be_bytes());
                    bytes.extend_from_slice(nal);
                }
            }
        }
        match self.samples.last_mut() {
            // A skipped frame (none are asked for, but the encoder may) lengthens the previous one.
            Some(prev) if skipped || bytes.is_empty() => prev.duration += duration,
            None if skipped || bytes.is_empty() => {
                return Err(h264(
                    &path,
                    "encoding",
                    "the first frame produced no picture",
                ))
            }
            _ => self.samples.push(Sample {
                bytes,
                key,
                duration,
            }),
        }
        Ok(())
    }

    /// Frames written so far (skipped ones merged into the previous).
    #[must_use]
    pub fn frames(&self) -> usize {
        self.samples.len()
    }

    /// The MP4 file's bytes (what [`finish`](Self::finish) writes).
    ///
    /// # Errors
    /// [`EvalError::Format`] for no frames or a muxing error.
    pub fn to_bytes(&self) -> Result<Vec<u8>, EvalError> {
        let (Some(sps), Some(pps)) = (&self.sps, &self.pps) else {
            return Err(h264(&self.path, "stream", "no frames (no parameter sets)"));
        };
        let brand = |s: &str| s.parse::<mp4::FourCC>().map_err(|e| mux(&self.path, e));
        let config = mp4::Mp4Config {
            major_brand: brand("isom")?,
            minor_version: 512,
            compatible_brands: vec![
                brand("isom")?,
                brand("iso2")?,
                brand("avc1")?,
                brand("mp41")?,
            ],
            timescale: 1000,
        };
        let m = |e| mux(&self.path, e);
        let mut w = mp4::Mp4Writer::write_start(Cursor::new(Vec::new()), &config).map_err(m)?;
        let dim = |v: usize| u16::try_from(v).unwrap_or(u16::MAX);
        w.add_track(&mp4::TrackConfig {
            track_type: mp4::TrackType::Video,
            timescale: TIMESCALE,
            language: "und".into(),
            media_conf: mp4::MediaConfig::AvcConfig(mp4::AvcConfig {
                width: dim(self.coded.0),
                height: dim(self.coded.1),
                seq_param_set: sps.clone(),
                pic_param_set: pps.clone(),
            }),
        })
        .map_err(m)?;
        let mut t = 0u64;
        for s in &self.samples {
            w.write_sample(
                1,
                &mp4::Mp4Sample {
                    start_time: t,
                    duration: s.duration,
                    rendering_offset: 0,
                    is_sync: s.key,
                    bytes: mp4::Bytes::copy_from_slice(&s.bytes),
                },
            )
            .map_err(m)?;
            t += u64::from(s.duration);
        }
        w.write_end().map_err(m)?;
        Ok(w.into_writer().into_inner())
    }

    /// Writes the file (atomically: an interrupted video leaves nothing); returns the number of frames.
    ///
    /// # Errors
    /// As [`to_bytes`](Self::to_bytes); [`EvalError::Io`] naming the file.
    pub fn finish(self) -> Result<usize, EvalError> {
        let bytes = self.to_bytes()?;
        crate::output::write_atomic(&self.path, &bytes)?;
        Ok(self.samples.len())
    }

    /// Drops the video without writing anything.
    pub fn discard(self) {}
}

/// A decoded MP4: the track's size, each frame's duration (hundredths of a second) and RGB pixels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Decoded {
    /// Coded width, pixels.
    pub width: usize,
    /// Coded height, pixels.
    pub height: usize,
    /// Each frame's duration.
    pub durations: Vec<u32>,
    /// Which frames are key frames.
    pub keys: Vec<bool>,
    /// Each frame's RGB pixels.
    pub frames: Vec<Vec<u8>>,
}

/// Reads an MP4 written by [`Mp4Writer`] back (the `mp4` crate's reader, OpenH264's decoder): the check that
/// the container and the stream agree.
///
/// # Errors
/// [`EvalError::Io`] / [`EvalError::Format`] naming the file.
pub fn decode(path: &Path) -> Result<Decoded, EvalError> {
    let bytes = std::fs::read(path).map_err(|source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let size = bytes.len() as u64;
    let m = |e| mux(path, e);
    let mut r = mp4::Mp4Reader::read_header(Cursor::new(bytes), size).map_err(m)?;
    let (id, width, height, sps, pps, count) = {
        let (id, track) = r
            .tracks()
            .iter()
            .find(|(_, t)| matches!(t.track_type(), Ok(mp4::TrackType::Video)))
            .ok_or_else(|| h264(path, "file", "no video track"))?;
        let avc = track
            .trak
            .mdia
            .minf
            .stbl
            .stsd
            .avc1
            .as_ref()
            .ok_or_else(|| h264(path, "file", "the video track is not H.264 (avc1)"))?;
        (
            *id,
            usize::from(avc.width),
            usize::from(avc.height),
            avc.avcc
                .sequence_parameter_sets
                .first()
                .map(|n| n.bytes.clone()),
            avc.avcc
                .picture_parameter_sets
                .first()
                .map(|n| n.bytes.clone()),
            track.sample_count(),
        )
    };
    let (Some(sps), Some(pps)) = (sps, pps) else {
        return Err(h264(path, "file", "no SPS/PPS in avcC"));
    };
    let mut dec = openh264::decoder::Decoder::new().map_err(|e| h264(path, "decoder set-up", e))?;
    let annex = |nal: &[u8]| [&[0, 0, 0, 1][..], nal].concat();
    let _ = dec
        .decode(&[annex(&sps), annex(&pps)].concat())
        .map_err(|e| h264(path, "decoding the parameter sets", e))?;
    let mut out = Decoded {
        width,
        height,
        durations: Vec::new(),
        keys: Vec::new(),
        frames: Vec::new(),
    };
    for k in 1..=count {
        let s = r
            .read_sample(id, k)
            .map_err(m)?
            .ok_or_else(|| h264(path, "file", format!("sample {k} of {count} missing")))?;
        // AVCC → Annex B for the decoder.
        let (mut packet, mut b) = (Vec::new(), &s.bytes[..]);
        while b.len() >= 4 {
            let n = u32::from_be_bytes([b[0], b[1], b[2], b[3]]) as usize;
            let nal = b.get(4..4 + n).ok_or_else(|| {
                h264(
                    path,
                    "file",
                    format!("sample {k}: NAL length {n} past its end"),
                )
            })?;
            packet.extend_from_slice(&annex(nal));
            b = &b[4 + n..];
        }
        let yuv = dec
            .decode(&packet)
            .map_err(|e| h264(path, &format!("decoding sample {k}"), e))?
            .ok_or_else(|| h264(path, "decoding", format!("sample {k} gave no picture")))?;
        let mut rgb = vec![0; width * height * 3];
        yuv.write_rgb8(&mut rgb);
        out.frames.push(rgb);
        out.durations.push(s.duration);
        out.keys.push(s.is_sync);
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
