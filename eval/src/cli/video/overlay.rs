//! Drawing the chain's state on a camera image: zones, tracks, the target, detections, the simulator's true
//! objects and the end effector, projected through a [`Pinhole`], and a text strip below the image.
//!
//! | mark | colour | what |
//! |---|---|---|
//! | ring of the zone's projected radius, centre dot | red | a CBF zone in force (`StepRecord::zones`) |
//! | ring, id beside it | green / grey | a track seen this frame / coasting |
//! | larger ring | yellow | the state machine's grasp target |
//! | dot | cyan | this frame's detections (probe or oracle) |
//! | × | white | true positions of the objects of interest (simulator; never seen by the chain) |
//! | dot | magenta | the end effector the chain saw |
//!
//! Text uses the report's 5×7 bitmap font (upper case), plus `|` drawn here for ‖·‖.

use nalgebra::Point3;
use probeact_sim_libero::RgbImage;

use super::camera::Pinhole;
use crate::intervention::StepRecord;
use crate::report::font;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// Zone rings.
pub const ZONE: Rgb = [235, 40, 40];
/// Tracks seen this frame.
pub const TRACK_SEEN: Rgb = [60, 225, 60];
/// Tracks not seen this frame.
pub const TRACK_COASTING: Rgb = [160, 160, 160];
/// The grasp target.
pub const TARGET: Rgb = [255, 215, 0];
/// Detections.
pub const DETECTION: Rgb = [0, 200, 255];
/// Simulator truth.
pub const TRUTH: Rgb = [255, 255, 255];
/// End effector.
pub const EE: Rgb = [255, 0, 255];
/// Strip background.
pub const STRIP_BG: Rgb = [20, 20, 20];
/// Strip text.
pub const STRIP_TEXT: Rgb = [235, 235, 235];

/// Every colour drawn (kept exact in the GIF's palettes).
pub const COLOURS: [Rgb; 9] = [
    ZONE,
    TRACK_SEEN,
    TRACK_COASTING,
    TARGET,
    DETECTION,
    TRUTH,
    EE,
    STRIP_BG,
    STRIP_TEXT,
];

/// Lines of the text strip.
pub const STRIP_LINES: usize = 3;

/// Line thickness and marker scale for an image of `size` pixels: 1 up to 191 px, then one more per 128.
#[must_use]
pub fn stroke(size: usize) -> usize {
    (size / 128).max(1)
}

/// Font scale for an image `size` pixels wide: 1 below 480, else 2 (5×7 glyphs stay legible, 40+ chars fit).
#[must_use]
pub fn font_scale(size: usize) -> usize {
    if size >= 480 {
        2
    } else {
        1
    }
}

/// Height of the text strip, pixels, at font `scale`.
#[must_use]
pub fn strip_height(scale: usize) -> usize {
    STRIP_LINES * line_height(scale) + 2 * scale
}

fn line_height(scale: usize) -> usize {
    9 * scale
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb) {
    if x < 0 || y < 0 || x as usize >= img.width || y as usize >= img.height {
        return;
    }
    let i = (y as usize * img.width + x as usize) * 3;
    img.data[i..i + 3].copy_from_slice(&c);
}

/// The pixel `(x, y)`; `None` outside the image.
#[must_use]
pub fn get(img: &RgbImage, x: usize, y: usize) -> Option<Rgb> {
    (x < img.width && y < img.height).then(|| {
        let i = (y * img.width + x) * 3;
        [img.data[i], img.data[i + 1], img.data[i + 2]]
    })
}

/// Every pixel whose centre lies within `r` of `(cx, cy)` (continuous coordinates), clipped to the image.
fn for_each_near(img: &RgbImage, cx: f64, cy: f64, r: f64, mut f: impl FnMut(i64, i64, f64)) {
    if !(cx.is_finite() && cy.is_finite() && r.is_finite()) {
        return;
    }
    let (w, h) = (img.width as f64, img.height as f64);
    let x0 = (cx - r - 1.0).floor().clamp(0.0, w) as i64;
    let x1 = (cx + r + 1.0).ceil().clamp(0.0, w) as i64;
    let y0 = (cy - r - 1.0).floor().clamp(0.0, h) as i64;
    let y1 = (cy + r + 1.0).ceil().clamp(0.0, h) as i64;
    for y in y0..y1 {
        for x in x0..x1 {
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
            if d <= r {
                f(x, y, d);
            }
        }
    }
}

/// A filled disc of radius `r` pixels.
pub fn disc(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: Rgb) {
    let mut hits = Vec::new();
    for_each_near(img, cx, cy, r.max(0.5), |x, y, _| hits.push((x, y)));
    for (x, y) in hits {
        put(img, x, y, c);
    }
}

/// A circle of radius `r` pixels, `width` pixels thick (centred on the radius).
pub fn ring(img: &mut RgbImage, cx: f64, cy: f64, r: f64, width: f64, c: Rgb) {
    let half = width.max(1.0) / 2.0;
    let mut hits = Vec::new();
    for_each_near(img, cx, cy, r + half, |x, y, d| {
        if d >= r - half {
            hits.push((x, y));
        }
    });
    for (x, y) in hits {
        put(img, x, y, c);
    }
}

/// An × of half-size `half` pixels, `width` thick.
pub fn cross(img: &mut RgbImage, cx: f64, cy: f64, half: usize, width: usize, c: Rgb) {
    let (x, y) = (cx.floor() as i64, cy.floor() as i64);
    let h = half as i64;
    for k in -h..=h {
        for t in 0..width.max(1) as i64 {
            put(img, x + k + t, y + k, c);
            put(img, x + k + t, y - k, c);
        }
    }
}

/// `s` with its top-left corner at `(x, y)`, in the report's font at `scale` (and `|` as a bar).
pub fn text(img: &mut RgbImage, x: usize, y: usize, scale: usize, s: &str, c: Rgb) {
    let scale = scale.max(1);
    for (i, ch) in s.chars().enumerate() {
        let x0 = (x + i * font::advance(scale)) as i64;
        if ch == '|' {
            for dy in 0..7 * scale {
                for dx in 0..scale {
                    put(img, x0 + (2 * scale + dx) as i64, (y + dy) as i64, c);
                }
            }
            continue;
        }
        for (dx, dy) in font::pixels(&ch.to_string(), scale) {
            put(img, x0 + dx as i64, (y + dy) as i64, c);
        }
    }
}

/// `img` with a [`strip_height`] band below it, filled with [`STRIP_BG`].
#[must_use]
pub fn with_strip(img: &RgbImage, scale: usize) -> RgbImage {
    let h = strip_height(scale);
    let mut data = img.data.clone();
    data.extend(std::iter::repeat_n(STRIP_BG, img.width * h).flatten());
    RgbImage {
        width: img.width,
        height: img.height + h,
        data,
    }
}

/// Writes `lines` into the strip that starts at row `top` (longer lines are cut at the image's width).
pub fn strip_text(img: &mut RgbImage, top: usize, scale: usize, lines: &[String]) {
    let fits = (img.width / font::advance(scale)).max(1);
    for (k, line) in lines.iter().take(STRIP_LINES).enumerate() {
        let s: String = line.chars().take(fits).collect();
        text(
            img,
            scale,
            top + scale + k * line_height(scale),
            scale,
            &s,
            STRIP_TEXT,
        );
    }
}

/// What is drawn on the image for one step.
#[derive(Debug, Clone, Copy)]
pub struct Marks<'a> {
    /// The chain's record.
    pub record: &'a StepRecord,
    /// True positions of the objects of interest, metres.
    pub truth: &'a [[f64; 3]],
    /// End effector the chain saw, metres.
    pub ee: Option<[f64; 3]>,
}

/// Draws `marks` projected through `cam` onto the image part of `img` (rows `0..cam.height`; the strip below
/// is left alone). Marks outside the image or behind the camera are skipped.
pub fn draw_marks(img: &mut RgbImage, cam: &Pinhole, marks: &Marks<'_>) {
    let s = stroke(cam.width.min(cam.height));
    let sf = s as f64;
    // Draw on a copy of the image part only, so rings near the bottom edge never spill into the strip.
    let mut scene = RgbImage {
        width: img.width,
        height: cam.height.min(img.height),
        data: img.data[..img.width * cam.height.min(img.height) * 3].to_vec(),
    };
    let proj = |p: &[f64; 3]| cam.project(&Point3::new(p[0], p[1], p[2]));
    for z in &marks.record.zones {
        if let (Some([u, v]), Some(r)) =
            (cam.project(&z.center), cam.radius_px(&z.center, z.radius))
        {
            ring(&mut scene, u, v, r, sf, ZONE);
            disc(&mut scene, u, v, sf, ZONE);
        }
    }
    for p in marks.truth {
        if let Some([u, v]) = proj(p) {
            cross(&mut scene, u, v, 2 * s + 1, s, TRUTH);
        }
    }
    for d in &marks.record.detections {
        if let Some([u, v]) = proj(d) {
            disc(&mut scene, u, v, 1.0 * sf, DETECTION);
        }
    }
    for t in &marks.record.tracks {
        let (id, seen) = (t.id, t.seen);
        let Some([u, v]) = proj(&t.position) else {
            continue;
        };
        let c = if seen { TRACK_SEEN } else { TRACK_COASTING };
        if marks.record.target == Some(id) {
            ring(&mut scene, u, v, 6.0 * sf, sf, TARGET);
        }
        ring(&mut scene, u, v, 3.5 * sf, sf, c);
        let (x, y) = (
            (u + 5.0 * sf).max(0.0) as usize,
            (v - 3.0 * sf).max(0.0) as usize,
        );
        text(&mut scene, x, y, 1, &id.to_string(), c);
    }
    if let Some(p) = marks.ee.as_ref().and_then(proj) {
        disc(&mut scene, p[0], p[1], 1.5 * sf, EE);
    }
    let n = scene.data.len();
    img.data[..n].copy_from_slice(&scene.data);
}

/// `CamelCase` or `snake_case` as upper-case words ("SoftEmptyGrasp" → "SOFT EMPTY GRASP").
#[must_use]
pub fn words(name: &str) -> String {
    let mut out = String::new();
    for (i, ch) in name.chars().enumerate() {
        if ch == '_' {
            out.push(' ');
            continue;
        }
        if i > 0 && ch.is_uppercase() && !out.ends_with(' ') {
            out.push(' ');
        }
        out.extend(ch.to_uppercase());
    }
    out
}

/// The serde name of a unit variant or externally tagged variant (`"PreGrasp"`, `{"Placed": {..}}`), as
/// [`words`]: robust to variants added later to the state machine's enums.
#[must_use]
pub fn variant_name<T: serde::Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => words(&s),
        Ok(serde_json::Value::Object(m)) => m.keys().next().map(|k| words(k)).unwrap_or_default(),
        _ => "?".into(),
    }
}

/// The three strip lines for control step `step`: step, phase and subtask; the last event and its step;
/// ‖a_cbf − a‖, what was sent and the zone count. `end` replaces the step on the final frame.
#[must_use]
pub fn strip_lines(
    step: usize,
    record: &StepRecord,
    last_event: Option<(usize, String)>,
    end: Option<&str>,
) -> Vec<String> {
    let head = match end {
        Some(e) => format!("END {step} {e}"),
        None => format!("STEP {step}"),
    };
    vec![
        format!(
            "{head}  {}  SUB {}",
            variant_name(&record.phase),
            record.subtask
        ),
        match last_event {
            Some((at, name)) => format!("EV {name} AT {at}"),
            None => "EV -".into(),
        },
        format!(
            "||A_CBF-A|| {:.3}  {}  Z{}",
            record.correction,
            variant_name(&record.command),
            record.zones.len()
        ),
    ]
}

#[cfg(test)]
mod tests;
