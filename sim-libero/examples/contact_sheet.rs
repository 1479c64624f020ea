//! A contact sheet of one task's agentview under every perturbation category and level:
//! `MUJOCO_GL=egl cargo run -p probeact-sim-libero --example contact_sheet -- SUITE TASK OUT.png [TILE_PX]`.
//!
//! Rows (labelled on the left; columns are levels 1…5, severities 1…10 for noise, draws 1…5 where a category
//! has no level): nominal and language (the image is the nominal one: only the instruction changes), camera,
//! robot init, light, background (5 draws), the five sensor noises, region shift, distractor (5 draws). Every tile
//! is init state 0, fixture seed 0, perturbation seed = column number, upright (as a person looks through the camera), robosuite's render preset.
//! Each tile but the noise ones is its own `Env::with_perturbation`; the noise tiles are `SensorNoise::apply` on
//! the nominal image at frame 0, which is what `Env::images` returns at the reset (tested in `tests/perturb.rs`).

use probeact_sim_libero::perturb::background::shipped_textures;
use probeact_sim_libero::perturb::layout::shipped_objects;
use probeact_sim_libero::perturb::{
    paraphrase, BackgroundPerturb, CameraPerturb, LayoutPerturb, LightPerturb, NoiseKind,
    Perturbation, RobotInitPerturb, SensorNoise,
};
use probeact_sim_libero::render::write_png;
use probeact_sim_libero::{
    find_task, CameraConfig, DataPaths, Env, EnvConfig, Orientation, RgbImage, Suite,
};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let (suite, task, out, tile) = match args.as_slice() {
        [_, s, t, o] => (s, t, o, 128),
        [_, s, t, o, px] => (s, t, o, px.parse()?),
        _ => return Err("usage: contact_sheet SUITE TASK OUT.png [TILE_PX]".into()),
    };
    let paths = DataPaths::from_env();
    let suite = Suite::from_name(suite)?;
    let name = find_task(&paths, suite, task)?.name;
    let cams = CameraConfig {
        size: tile,
        orientation: Orientation::Upright,
        ..CameraConfig::default()
    };
    let shot = |p: &Perturbation| -> Res<RgbImage> {
        let mut e = Env::with_perturbation(&paths, suite, task, EnvConfig::default(), p)?;
        e.enable_cameras(cams.clone())?;
        e.reset(0, 0)?;
        Ok(e.render_images()?.ok_or("no images")?.agentview.clone())
    };
    let levels = |f: &dyn Fn(u8) -> Res<Perturbation>| -> Res<Vec<RgbImage>> {
        (1..=5u8).map(|k| shot(&f(k)?)).collect()
    };
    let nominal = shot(&Perturbation::None)?;
    let language = Perturbation::Language {
        instruction: paraphrase(&paths, suite, &name)?,
    };
    let mut rows: Vec<(String, Vec<RgbImage>)> = vec![(
        "NOMINAL LANG".into(),
        vec![nominal.clone(), shot(&language)?],
    )];
    rows.push((
        "CAMERA".into(),
        levels(&|k| {
            Ok(Perturbation::Camera(CameraPerturb::sample(
                k,
                u64::from(k),
            )?))
        })?,
    ));
    rows.push((
        "ROBOT".into(),
        levels(&|k| {
            Ok(Perturbation::RobotInit(RobotInitPerturb {
                level: k,
                seed: u64::from(k),
            }))
        })?,
    ));
    rows.push((
        "LIGHT".into(),
        levels(&|k| Ok(Perturbation::Light(LightPerturb::sample(k, u64::from(k))?)))?,
    ));
    let textures = shipped_textures(&paths)?;
    rows.push((
        "BACKGROUND".into(),
        levels(&|k| {
            Ok(Perturbation::Background(BackgroundPerturb::sample(
                &textures,
                u64::from(k),
            )?))
        })?,
    ));
    for (kind, label) in NoiseKind::ALL
        .iter()
        .zip(["MOTION", "GAUSS", "ZOOM", "FOG", "GLASS"])
    {
        let tiles = (1..=10u8)
            .map(|severity| {
                SensorNoise {
                    kind: *kind,
                    severity,
                    seed: 1,
                }
                .apply(&nominal, 0)
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push((label.into(), tiles));
    }
    rows.push((
        "SHIFT".into(),
        levels(&|k| {
            Ok(Perturbation::Layout(LayoutPerturb::RegionShift {
                level: k,
                seed: u64::from(k),
            }))
        })?,
    ));
    let objects = shipped_objects(&paths)?;
    rows.push((
        "DISTRACTOR".into(),
        levels(&|k| {
            let object = objects[(usize::from(k) * 13) % objects.len()].clone();
            Ok(Perturbation::Layout(LayoutPerturb::Distractor {
                object,
                seed: u64::from(k),
            }))
        })?,
    ));
    // How much each tile differs from the nominal image (mean |Δ| per channel value, 0-255).
    for (label, tiles) in &rows {
        let d: Vec<String> = tiles
            .iter()
            .map(|t| format!("{:.1}", t.mean_abs_diff(&nominal).unwrap_or(f64::NAN)))
            .collect();
        println!("{label}: {}", d.join(" "));
    }
    let sheet = compose(&rows, tile as usize);
    write_png(std::path::Path::new(out), &sheet)?;
    println!(
        "{out}: {}×{} px, {} rows",
        sheet.width,
        sheet.height,
        rows.len()
    );
    Ok(())
}

const GAP: usize = 2;
const SCALE: usize = 2;
const LABEL_W: usize = 4 * SCALE * 10 + 8;
const HEADER_H: usize = 6 * SCALE + 6;

/// Tiles on a white canvas with row labels and a header of column numbers.
fn compose(rows: &[(String, Vec<RgbImage>)], tile: usize) -> RgbImage {
    let cols = rows.iter().map(|r| r.1.len()).max().unwrap_or(1);
    let width = LABEL_W + cols * (tile + GAP);
    let height = HEADER_H + rows.len() * (tile + GAP);
    let mut img = RgbImage {
        width,
        height,
        data: vec![255; width * height * 3],
    };
    for c in 0..cols {
        let x = LABEL_W + c * (tile + GAP) + tile / 2 - 4 * SCALE;
        text(&mut img, x, 3, &(c + 1).to_string());
    }
    for (r, (label, tiles)) in rows.iter().enumerate() {
        let y = HEADER_H + r * (tile + GAP);
        for (i, word) in label.split(' ').enumerate() {
            text(&mut img, 4, y + tile / 2 - 6 * SCALE + i * 7 * SCALE, word);
        }
        for (c, t) in tiles.iter().enumerate() {
            let x = LABEL_W + c * (tile + GAP);
            for row in 0..t.height.min(tile) {
                let src = &t.data[row * t.width * 3..(row * t.width + t.width.min(tile)) * 3];
                let at = ((y + row) * width + x) * 3;
                img.data[at..at + src.len()].copy_from_slice(src);
            }
        }
    }
    img
}

/// 3×5 glyphs, one row per `u8` (bits 2…0 = left…right).
fn glyph(c: char) -> [u8; 5] {
    match c {
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [3, 4, 4, 4, 3],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [3, 4, 5, 5, 3],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [2, 5, 5, 5, 2],
        'P' => [6, 5, 6, 4, 4],
        'R' => [6, 5, 6, 5, 5],
        'S' => [3, 4, 2, 1, 6],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'Z' => [7, 1, 2, 4, 7],
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [6, 1, 2, 4, 7],
        '3' => [6, 1, 2, 1, 6],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 6, 1, 6],
        '6' => [3, 4, 7, 5, 7],
        '7' => [7, 1, 2, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 6],
        _ => [0; 5],
    }
}

fn text(img: &mut RgbImage, x: usize, y: usize, s: &str) {
    for (i, c) in s.chars().enumerate() {
        for (r, bits) in glyph(c).iter().enumerate() {
            for b in 0..3 {
                if bits & (4 >> b) == 0 {
                    continue;
                }
                for dy in 0..SCALE {
                    for dx in 0..SCALE {
                        let (px, py) = (x + (i * 4 + b) * SCALE + dx, y + (r * SCALE) + dy);
                        if px < img.width && py < img.height {
                            let at = (py * img.width + px) * 3;
                            img.data[at..at + 3].copy_from_slice(&[0, 0, 0]);
                        }
                    }
                }
            }
        }
    }
}
