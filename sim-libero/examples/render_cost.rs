//! Where a two-camera draw's time goes on this machine's GL: the same scene and state drawn with variants of the
//! render model's visual settings (image size, 4× multisampling, reflections), the variants interleaved round by
//! round so that a noisy machine loads them alike; prints the fastest and the median per variant, in ms.
//! Only `robosuite` at 256² gives robosuite's images (see `Preset`); the rest are for measurement.
//!
//! ```text
//! cargo run --release -p probeact-sim-libero --example render_cost -- [ROUNDS] [DRAWS_PER_ROUND]
//! ```

use probeact_sim_libero::render::Cameras;
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Suite};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let rounds = args.first().copied().unwrap_or(5).max(1);
    let draws = args.get(1).copied().unwrap_or(5).max(1);
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::from_name("libero_spatial")?,
        "0",
        EnvConfig::default(),
    )?;
    env.reset(0, 0)?;
    let m = env.model();
    println!(
        "libero_spatial task 0 init 0: {} lights (casting shadows: {}), {} of {} materials reflective, offsamples {}",
        m.light_castshadow().len(),
        m.light_castshadow().iter().filter(|c| **c).count(),
        m.mat_reflectance().iter().filter(|r| **r > 0.0).count(),
        m.mat_reflectance().len(),
        m.vis().quality.offsamples
    );
    // (name, size, no multisampling, no reflections)
    let variants = [
        ("robosuite 256", 256, false, false),
        ("robosuite 128", 128, false, false),
        ("no MSAA 256", 256, true, false),
        ("no MSAA 128", 128, true, false),
        ("no reflections 256", 256, false, true),
        ("no MSAA, no reflections 128", 128, true, true),
    ];
    let mut cams = Vec::new();
    for (_, size, no_msaa, no_reflect) in variants {
        let mut model = env.model().clone();
        if no_msaa {
            model.vis_mut().quality.offsamples = 0;
        }
        if no_reflect {
            model.mat_reflectance_mut().fill(0.0);
        }
        let mut c = Cameras::new(
            &model,
            CameraConfig {
                size,
                ..CameraConfig::default()
            },
        )?;
        env.render(&mut c)?; // GL warm-up
        cams.push(c);
    }
    let mut times = vec![Vec::new(); variants.len()];
    for _ in 0..rounds {
        for (c, t) in cams.iter_mut().zip(&mut times) {
            let t0 = Instant::now();
            for _ in 0..draws {
                env.render(c)?;
            }
            t.push(t0.elapsed().as_secs_f64() * 1e3 / draws as f64);
        }
    }
    for ((name, ..), mut t) in variants.iter().zip(times) {
        t.sort_by(f64::total_cmp);
        println!(
            "{name:28} fastest {:7.1} ms, median {:7.1} ms per two-camera draw ({rounds} rounds of {draws})",
            t[0],
            t[t.len() / 2]
        );
    }
    Ok(())
}
