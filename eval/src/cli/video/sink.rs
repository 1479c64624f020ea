//! Where frames go: a GIF, an MP4, or memory (the first arm of a side-by-side video waits there for the
//! second), chosen by the output's extension; and [`side_by_side`], both arms of a paired episode in one frame.

use std::path::Path;

use probeact_sim_libero::RgbImage;

use super::animation::GifWriter;
use super::movie::Mp4Writer;
use super::overlay;
use crate::error::EvalError;

/// The video file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Animated GIF (256 colours a frame).
    Gif,
    /// MP4, H.264.
    Mp4,
}

impl Format {
    /// The format `path`'s extension names (`.gif`, `.mp4`, any case).
    ///
    /// # Errors
    /// [`EvalError::Config`] naming `field` for any other extension.
    pub fn of_path(path: &Path, field: &str) -> Result<Self, EvalError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gif") => Ok(Self::Gif),
            Some("mp4") => Ok(Self::Mp4),
            _ => Err(EvalError::Config {
                field: field.into(),
                reason: format!(
                    "{}: the extension names the format: .mp4 (H.264) or .gif",
                    path.display()
                ),
            }),
        }
    }

    /// The file extension.
    #[must_use]
    pub fn extension(self) -> &'static str {
        match self {
            Self::Gif => "gif",
            Self::Mp4 => "mp4",
        }
    }
}

/// A frame consumer.
#[derive(Debug)]
pub enum Sink {
    /// Encoded into a GIF.
    Gif(GifWriter),
    /// Encoded into an MP4.
    Mp4(Box<Mp4Writer>),
    /// Kept, with each frame's duration in hundredths of a second.
    Memory(Vec<(RgbImage, u16)>),
}

impl Sink {
    /// A file sink for `path` in `format`.
    ///
    /// # Errors
    /// As [`GifWriter::create`] and [`Mp4Writer::create`].
    pub fn create(
        format: Format,
        path: &Path,
        width: usize,
        height: usize,
        delay_cs: u16,
        quant_speed: i32,
    ) -> Result<Self, EvalError> {
        Ok(match format {
            Format::Gif => Self::Gif(
                GifWriter::create(path, width, height, delay_cs, quant_speed)?
                    .with_reserved(&overlay::COLOURS),
            ),
            Format::Mp4 => Self::Mp4(Box::new(Mp4Writer::create(path, width, height, delay_cs)?)),
        })
    }

    /// Appends a frame shown `delay_cs` hundredths of a second.
    ///
    /// # Errors
    /// The writer's shape, encoding and I/O errors.
    pub fn push(&mut self, img: &RgbImage, delay_cs: u16) -> Result<(), EvalError> {
        match self {
            Self::Gif(g) => g.push_delayed(img, delay_cs),
            Self::Mp4(m) => m.push_delayed(img, delay_cs),
            Self::Memory(v) => {
                v.push((img.clone(), delay_cs));
                Ok(())
            }
        }
    }

    /// Frames so far.
    #[must_use]
    pub fn frames(&self) -> usize {
        match self {
            Self::Gif(g) => g.frames(),
            Self::Mp4(m) => m.frames(),
            Self::Memory(v) => v.len(),
        }
    }

    /// Writes the file (nothing for memory); returns the number of frames.
    ///
    /// # Errors
    /// The writer's encoding and I/O errors.
    pub fn finish(self) -> Result<usize, EvalError> {
        match self {
            Self::Gif(g) => g.finish(),
            Self::Mp4(m) => m.finish(),
            Self::Memory(v) => Ok(v.len()),
        }
    }
}

/// Pixels between the two panels of a side-by-side frame.
pub const GAP: usize = 4;

/// `left` and `right` in one frame (`GAP` strip-coloured columns between), each labelled in its top-left
/// corner; a panel of another height is cut or padded at the bottom.
#[must_use]
pub fn pair_frame(left: &RgbImage, right: &RgbImage, labels: [&str; 2]) -> RgbImage {
    let (lw, rw) = (left.width, right.width);
    let (width, height) = (lw + GAP + rw, left.height.max(right.height));
    let mut data = Vec::with_capacity(width * height * 3);
    for y in 0..height {
        for (img, w) in [(left, lw), (right, rw)] {
            if y < img.height {
                data.extend_from_slice(&img.data[y * w * 3..][..w * 3]);
            } else {
                data.extend(std::iter::repeat_n(overlay::STRIP_BG, w).flatten());
            }
            if std::ptr::eq(img, left) {
                data.extend(std::iter::repeat_n(overlay::STRIP_BG, GAP).flatten());
            }
        }
    }
    let mut out = RgbImage {
        width,
        height,
        data,
    };
    let scale = overlay::font_scale(lw.min(rw));
    for (x0, label) in [(0, labels[0]), (lw + GAP, labels[1])] {
        let w = label.chars().count() * 6 * scale + 4 * scale;
        for y in 0..9 * scale {
            for x in x0..(x0 + w).min(width) {
                let i = (y * width + x) * 3;
                out.data[i..i + 3].copy_from_slice(&overlay::STRIP_BG);
            }
        }
        overlay::text(
            &mut out,
            x0 + 2 * scale,
            scale,
            scale,
            label,
            overlay::STRIP_TEXT,
        );
    }
    out
}

/// Both arms' frames as one video into `sink`: frame k shows each arm's frame k (an arm that ended holds its
/// last frame, the outcome); each frame lasts as long as the longer of the two. Returns the frames written.
///
/// # Errors
/// The sink's errors.
pub fn side_by_side(
    left: &[(RgbImage, u16)],
    right: &[(RgbImage, u16)],
    labels: [&str; 2],
    sink: &mut Sink,
) -> Result<usize, EvalError> {
    let n = left.len().max(right.len());
    for k in 0..n {
        let (Some(l), Some(r)) = (left.get(k).or(left.last()), right.get(k).or(right.last()))
        else {
            break;
        };
        // An arm's last frame is its hold frame: held at the very end, else shown for the other arm's step.
        let own = |frames: &[(RgbImage, u16)], d: u16| match k + 1 {
            j if j < frames.len() => d,
            j if j == frames.len() && j == n => d,
            _ => 0,
        };
        let delay = own(left, l.1).max(own(right, r.1));
        sink.push(&pair_frame(&l.0, &r.0, labels), delay.max(1))?;
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn flat(w: usize, h: usize, c: [u8; 3]) -> RgbImage {
        RgbImage {
            width: w,
            height: h,
            data: std::iter::repeat_n(c, w * h).flatten().collect(),
        }
    }

    #[test]
    fn the_extension_names_the_format() {
        assert_eq!(
            Format::of_path(Path::new("a/ep.MP4"), "--out").unwrap(),
            Format::Mp4
        );
        assert_eq!(
            Format::of_path(Path::new("ep.gif"), "--out").unwrap(),
            Format::Gif
        );
        let e = Format::of_path(Path::new("ep.avi"), "--out").unwrap_err();
        assert!(
            e.to_string().contains("--out") && e.to_string().contains(".mp4"),
            "{e}"
        );
        assert!(Format::of_path(Path::new("ep"), "--out").is_err());
    }

    #[test]
    fn both_arms_share_a_frame_and_the_shorter_holds_its_last() {
        let (red, green, blue) = ([200, 0, 0], [0, 200, 0], [0, 0, 200]);
        // Baseline: 3 frames (the last held 200 cs); ProbeAct: 1 frame then its hold.
        let left = vec![
            (flat(20, 12, red), 5),
            (flat(20, 12, red), 5),
            (flat(20, 12, green), 200),
        ];
        let right = vec![(flat(20, 12, blue), 5), (flat(20, 12, green), 200)];
        let mut sink = Sink::Memory(Vec::new());
        assert_eq!(
            side_by_side(&left, &right, ["B", "P"], &mut sink).unwrap(),
            3
        );
        let Sink::Memory(out) = sink else {
            unreachable!()
        };
        let delays: Vec<u16> = out.iter().map(|f| f.1).collect();
        // Frame 1: ProbeAct's hold frame shown for one of baseline's steps; the final pair held 2 s.
        assert_eq!(delays, vec![5, 5, 200]);
        let img = &out[2].0;
        assert_eq!((img.width, img.height), (20 + GAP + 20, 12));
        let px = |x: usize, y: usize| overlay::get(img, x, y).unwrap();
        // Below the label: the left panel, the gap, the right panel (ProbeAct holding its last frame).
        assert_eq!(px(5, 11), green);
        assert_eq!(px(21, 11), overlay::STRIP_BG);
        assert_eq!(px(30, 11), green);
        assert_eq!(overlay::get(&out[1].0, 30, 11).unwrap(), green);
        assert_eq!(overlay::get(&out[0].0, 30, 11).unwrap(), blue);
        // The label's box is drawn over the top-left corner of each panel.
        assert_eq!(px(0, 0), overlay::STRIP_BG);
        assert_eq!(px(24, 0), overlay::STRIP_BG);
    }
}
