//! 256-colour palettes for GIF frames that keep the overlay's colours exact.
//!
//! NeuQuant (what `gif::Frame::from_rgb_speed` uses) learns its palette from a sample of the pixels, so a mark
//! of a few pixels in a colour found nowhere else (a 3-pixel end-effector dot, a detection) is often not
//! sampled and comes out as the nearest scene colour: in a 451-frame LIBERO video not one magenta or cyan
//! pixel survived. Here the reserved colours get their own palette entries, every pixel of exactly such a
//! colour maps to its entry, and NeuQuant fits the other `256 − reserved` entries to the remaining pixels
//! (or, when those have few enough distinct colours, the palette is exact).

use std::collections::HashMap;

use super::overlay::Rgb;

/// Reserved colours at most (the rest of the 256 entries are the scene's).
pub const MAX_RESERVED: usize = 64;

/// A quantised frame: the palette (RGB triples, at most 256) and one palette index per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Indexed {
    /// `3 × entries` bytes.
    pub palette: Vec<u8>,
    /// One index per pixel, row-major.
    pub indices: Vec<u8>,
}

/// Quantises the RGB pixels `rgb` (3 bytes each) to at most 256 colours, the first `reserved.len()` entries
/// being `reserved` (duplicates removed, at most [`MAX_RESERVED`]); NeuQuant runs at `speed` (1 … 30).
#[must_use]
pub fn quantize(rgb: &[u8], reserved: &[Rgb], speed: i32) -> Indexed {
    let mut fixed: Vec<Rgb> = Vec::new();
    for c in reserved.iter().take(MAX_RESERVED) {
        if !fixed.contains(c) {
            fixed.push(*c);
        }
    }
    let room = 256 - fixed.len();
    let reserved_index = |p: &[u8]| fixed.iter().position(|c| c[..] == p[..]);
    // Distinct scene colours, as long as they fit the room left.
    let mut exact: HashMap<Rgb, u8> = HashMap::new();
    let mut fits = true;
    for p in rgb.chunks_exact(3) {
        if reserved_index(p).is_some() {
            continue;
        }
        let c = [p[0], p[1], p[2]];
        if !exact.contains_key(&c) {
            if exact.len() == room {
                fits = false;
                break;
            }
            let i = (fixed.len() + exact.len()) as u8;
            exact.insert(c, i);
        }
    }
    let mut palette: Vec<u8> = fixed.iter().flatten().copied().collect();
    if fits {
        let mut scene: Vec<(&Rgb, &u8)> = exact.iter().collect();
        scene.sort_by_key(|(_, i)| **i);
        palette.extend(scene.iter().flat_map(|(c, _)| c.iter().copied()));
        let indices = rgb
            .chunks_exact(3)
            .map(|p| match reserved_index(p) {
                Some(i) => i as u8,
                None => exact.get(&[p[0], p[1], p[2]]).copied().unwrap_or(0),
            })
            .collect();
        return Indexed { palette, indices };
    }
    let scene: Vec<u8> = rgb
        .chunks_exact(3)
        .filter(|p| reserved_index(p).is_none())
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    let nq = color_quant::NeuQuant::new(speed.clamp(1, 30), room, &scene);
    palette.extend(nq.color_map_rgb());
    let base = fixed.len();
    let indices = rgb
        .chunks_exact(3)
        .map(|p| match reserved_index(p) {
            Some(i) => i as u8,
            // NeuQuant's indices are below `room`, so base + index < 256.
            None => (base + nq.index_of(&[p[0], p[1], p[2], 255])) as u8,
        })
        .collect();
    Indexed { palette, indices }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn colour(ix: &Indexed, k: usize) -> Rgb {
        let i = usize::from(ix.indices[k]) * 3;
        [ix.palette[i], ix.palette[i + 1], ix.palette[i + 2]]
    }

    /// A 64×64 gradient (4096 colours) with a few pixels of two rare colours.
    fn scene_with_marks() -> (Vec<u8>, Vec<usize>) {
        let mut rgb = Vec::new();
        for y in 0..64u8 {
            for x in 0..64u8 {
                rgb.extend([x * 4, y * 4, 128]);
            }
        }
        let marks = vec![100, 101, 2000, 4095];
        for (n, k) in marks.iter().enumerate() {
            let c = if n % 2 == 0 {
                [255, 0, 255]
            } else {
                [0, 200, 255]
            };
            rgb[k * 3..k * 3 + 3].copy_from_slice(&c);
        }
        (rgb, marks)
    }

    #[test]
    fn reserved_colours_survive_exactly_and_the_rest_stays_close() {
        let (rgb, marks) = scene_with_marks();
        let ix = quantize(&rgb, &[[255, 0, 255], [0, 200, 255], [255, 0, 255]], 10);
        assert!(ix.palette.len() <= 256 * 3 && ix.palette.len().is_multiple_of(3));
        assert_eq!(
            &ix.palette[..6],
            &[255, 0, 255, 0, 200, 255],
            "duplicates dropped"
        );
        assert_eq!(ix.indices.len(), 64 * 64);
        for (n, k) in marks.iter().enumerate() {
            let want = if n % 2 == 0 {
                [255, 0, 255]
            } else {
                [0, 200, 255]
            };
            assert_eq!(colour(&ix, *k), want);
        }
        let err: f64 = (0..64 * 64)
            .filter(|k| !marks.contains(k))
            .map(|k| {
                let c = colour(&ix, k);
                (0..3)
                    .map(|j| f64::from(c[j].abs_diff(rgb[k * 3 + j])))
                    .sum::<f64>()
                    / 3.0
            })
            .sum::<f64>()
            / (64.0 * 64.0 - 4.0);
        assert!(err < 8.0, "mean error {err}");
    }

    #[test]
    fn few_colours_are_kept_exactly() {
        let rgb = [1, 2, 3, 9, 9, 9, 1, 2, 3, 255, 0, 0];
        let ix = quantize(&rgb, &[[255, 0, 0]], 10);
        assert_eq!(ix.indices, vec![1, 2, 1, 0]);
        assert_eq!(ix.palette, vec![255, 0, 0, 1, 2, 3, 9, 9, 9]);
        assert_eq!(quantize(&[], &[], 10).indices, Vec::<u8>::new());
    }

    proptest! {
        /// Any image, any reserved set: every index is in the palette, reserved pixels map to themselves.
        #[test]
        fn indices_are_valid_and_reserved_pixels_exact(
            px in proptest::collection::vec(any::<[u8; 3]>(), 1..600),
            reserved in proptest::collection::vec(any::<[u8; 3]>(), 0..12),
        ) {
            let rgb: Vec<u8> = px.iter().flatten().copied().collect();
            let ix = quantize(&rgb, &reserved, 10);
            let entries = ix.palette.len() / 3;
            prop_assert!((1..=256).contains(&entries));
            for (k, p) in px.iter().enumerate() {
                prop_assert!(usize::from(ix.indices[k]) < entries);
                if reserved.contains(p) {
                    prop_assert_eq!(colour(&ix, k), *p);
                }
            }
        }
    }
}
