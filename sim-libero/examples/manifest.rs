//! Writes a benchmark manifest from the installed data:
//! `cargo run -p probeact-sim-libero --example manifest -- default|paper OUT.json`
//! (`default`: libero_spatial × 10 tasks × 7 categories × 1 = 70 episodes; `paper`: LIBERO-plus's size, 10,040).
//! It reads the file back with `Manifest::read_json` (which re-checks every episode) and prints the counts.

use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Manifest, ManifestConfig};
use probeact_sim_libero::DataPaths;
use std::collections::BTreeMap;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, scale, out] = args.as_slice() else {
        return Err("usage: manifest default|paper OUT.json".into());
    };
    let config = match scale.as_str() {
        "default" => ManifestConfig::default(),
        "paper" => ManifestConfig::paper_scale(),
        other => return Err(format!("unknown scale {other:?} (default or paper)").into()),
    };
    let inputs = ManifestInputs::from_data(&DataPaths::from_env(), &config.suites)?;
    let manifest = Manifest::build(&config, &inputs)?;
    manifest.write_json(Path::new(out))?;
    let back = Manifest::read_json(Path::new(out))?;
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for e in &back.episodes {
        *counts.entry(format!("{:?}", e.category)).or_default() += 1;
    }
    println!("{out}: {} episodes, {counts:?}", back.episodes.len());
    Ok(())
}
