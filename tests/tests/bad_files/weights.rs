//! Weight files (safetensors with a JSON header in the metadata): the probe's and BcPolicy's. Truncation at
//! many points, bit flips in the header, header fields of the wrong type or out of range, and tensors
//! missing, misshapen or non-finite. Dtype and shape mismatches of the probe's tensors are covered in
//! probe's `tests/probe_file.rs` (`regression_probe_load_errors_name_the_file`).

use super::{cuts, flipped, flips, names, scratch};
use probeact_eval::policy::bc::file::WeightDtype;
use probeact_eval::policy::bc::{BcConfig, BcNet, BcPolicy, Normalizer, Tokenizer};
use probeact_probe::{
    MlpConfig, Pca, PcaConfig, Pooling, ProbeConfig, ProbeMlp, SliceRows, TargetScaling,
    TrainedProbe,
};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tch::Device;

type Tensors = Vec<(String, Dtype, Vec<usize>, Vec<u8>)>;
/// One edit of a JSON header.
type HeaderEdit = Box<dyn Fn(&mut serde_json::Value)>;

/// Rewrites the safetensors file `src` into `dst` after `edit` has changed its tensors and metadata.
fn rewrite(src: &Path, dst: &Path, edit: impl FnOnce(&mut Tensors, &mut HashMap<String, String>)) {
    let bytes = std::fs::read(src).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
    let mut meta = meta.metadata().clone().unwrap();
    let mut tensors: Tensors = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.dtype(), t.shape().to_vec(), t.data().to_vec()))
        .collect();
    edit(&mut tensors, &mut meta);
    let views: Vec<_> = tensors
        .iter()
        .map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap()))
        .collect();
    safetensors::tensor::serialize_to_file(views, Some(meta), dst).unwrap();
}

/// Edits the JSON header stored under `key`.
fn edit_header(
    meta: &mut HashMap<String, String>,
    key: &str,
    f: impl FnOnce(&mut serde_json::Value),
) {
    let mut h: serde_json::Value = serde_json::from_str(&meta[key]).unwrap();
    f(&mut h);
    meta.insert(key.into(), h.to_string());
}

/// Length of the safetensors header (8-byte prefix + JSON).
fn header_len(bytes: &[u8]) -> usize {
    8 + u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize
}

/// A small untrained probe (PCA fitted on smooth synthetic rows), saved to `dir/probe.safetensors`.
fn probe_file(dir: &Path) -> PathBuf {
    tch::set_num_threads(1);
    let config = ProbeConfig {
        layer: Some(1),
        pooling: Pooling::ImgMean,
        pca: PcaConfig {
            n_components: 4,
            ..PcaConfig::default()
        },
        mlp: MlpConfig {
            hidden: vec![8],
            slots: 2,
            dropout: 0.1,
        },
        confidence_threshold: 0.5,
    };
    let x: Vec<f32> = (0..40 * 12)
        .map(|i| ((i as f32) * 0.37).sin() * (1.0 + (i % 13) as f32))
        .collect();
    let pca = Pca::fit(
        &mut SliceRows::new(&x, 12, 8).unwrap(),
        &config.pca,
        Device::Cpu,
    )
    .unwrap();
    let mlp = ProbeMlp::new(4, &config.mlp, Device::Cpu).unwrap();
    let target = TargetScaling {
        mean: [0.0; 3],
        std: [1.0; 3],
    };
    let probe = TrainedProbe::from_parts(config, pca, 1.0, target, mlp).unwrap();
    let path = dir.join("probe.safetensors");
    probe
        .save(&path, serde_json::json!({"test": "bad_files"}))
        .unwrap();
    path
}

/// A tiny random BcPolicy saved to `dir/bc.safetensors` (f32).
fn bc_file(dir: &Path) -> PathBuf {
    tch::set_num_threads(1);
    let c = BcConfig {
        image_size: 64,
        grid: 16,
        dim: 16,
        layers: 1,
        heads: 2,
        mlp_ratio: 2,
        max_words: 12,
        hash_buckets: 8,
        chunk: 2,
    };
    let tok = Tokenizer::build(["put the bowl on the plate"], 8, 12);
    let net = BcNet::new(&c, tok.table_size(), Device::Cpu, 5).unwrap();
    let policy = BcPolicy::new(net, tok, Normalizer::identity()).unwrap();
    let path = dir.join("bc.safetensors");
    policy
        .save(&path, WeightDtype::F32, serde_json::Value::Null)
        .unwrap();
    path
}

/// Cuts and header bit flips of `good` through `load`: every cut is an error naming the file; every flip is
/// an error naming the file or a load (a flip in free-form metadata, or a digit of a number that stays in
/// range, is not detectable without a checksum). Returns (flip errors, flip loads).
fn cut_and_flip<T>(
    dir: &Path,
    good: &Path,
    load: impl Fn(&Path) -> Result<T, String>,
) -> (usize, usize) {
    let bytes = std::fs::read(good).unwrap();
    let header = header_len(&bytes);
    let bad = dir.join("bad.safetensors");
    for cut in cuts(bytes.len(), header) {
        std::fs::write(&bad, &bytes[..cut]).unwrap();
        let e = load(&bad)
            .err()
            .unwrap_or_else(|| panic!("cut at {cut} loaded"));
        names(&e, &bad, &[]);
    }
    let (mut errors, mut loads) = (0, 0);
    for (at, bit) in flips(0..header, 300, 11) {
        std::fs::write(&bad, flipped(&bytes, at, bit)).unwrap();
        match load(&bad) {
            Err(e) => {
                names(&e, &bad, &[]);
                errors += 1;
            }
            Ok(_) => loads += 1,
        }
    }
    (errors, loads)
}

#[test]
fn probe_files_cut_or_flipped_name_the_file() {
    let dir = scratch("weights_probe_cut");
    let good = probe_file(&dir);
    let load = |p: &Path| TrainedProbe::load(p, Device::Cpu).map_err(|e| e.to_string());
    assert!(load(&good).is_ok());
    let (errors, loads) = cut_and_flip(&dir, &good, load);
    eprintln!("probe header flips: {errors} errors, {loads} loads");
    // Most header bytes are structure (JSON syntax, names, dtypes, shapes, offsets).
    assert!(errors > 200, "{errors} errors, {loads} loads");
}

#[test]
fn probe_header_fields_of_the_wrong_kind_name_the_file_and_the_field() {
    let dir = scratch("weights_probe_header");
    let good = probe_file(&dir);
    let bad = dir.join("bad.safetensors");
    let cases: Vec<(&str, HeaderEdit)> = vec![
        (
            "invalid type",
            Box::new(|h| h["feature_dim"] = "many".into()),
        ),
        (
            "missing field `config`",
            Box::new(|h| {
                h.as_object_mut().unwrap().remove("config");
            }),
        ),
        (
            "pca_dim 5 vs config 4",
            Box::new(|h| h["pca_dim"] = 5.into()),
        ),
        (
            "pooling.grid",
            Box::new(|h| {
                h["config"]["pooling"] = serde_json::json!({"kind": "img_spatial", "grid": 0})
            }),
        ),
        (
            "unknown variant `img_wavelet`",
            Box::new(|h| h["config"]["pooling"] = serde_json::json!({"kind": "img_wavelet"})),
        ),
        (
            "mlp.dropout",
            Box::new(|h| h["config"]["mlp"]["dropout"] = 1.5.into()),
        ),
        ("version 2", Box::new(|h| h["version"] = 2.into())),
    ];
    for (word, edit) in cases {
        rewrite(&good, &bad, |_, meta| {
            edit_header(meta, "probeact_probe", edit)
        });
        let e = TrainedProbe::load(&bad, Device::Cpu).expect_err(word);
        names(&e, &bad, &[word]);
    }
}

#[test]
fn bc_files_cut_or_flipped_name_the_file() {
    let dir = scratch("weights_bc_cut");
    let good = bc_file(&dir);
    let load = |p: &Path| {
        BcPolicy::load(p, Device::Cpu)
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    assert!(load(&good).is_ok());
    let (errors, loads) = cut_and_flip(&dir, &good, load);
    eprintln!("BcPolicy header flips: {errors} errors, {loads} loads");
    assert!(errors > 200, "{errors} errors, {loads} loads");
}

#[test]
fn bc_tensors_missing_extra_or_non_finite_name_the_file_and_the_tensor() {
    let dir = scratch("weights_bc_tensors");
    let good = bc_file(&dir);
    let bad = dir.join("bad.safetensors");
    let load_err = || BcPolicy::load(&bad, Device::Cpu).map(|_| ()).unwrap_err();
    rewrite(&good, &bad, |t, _| {
        t.retain(|t| t.0 != "net.output.head.weight")
    });
    names(&load_err(), &bad, &["net.output.head.weight", "missing"]);
    rewrite(&good, &bad, |t, _| {
        let mut extra = t[0].clone();
        extra.0 = "net.block9.qkv.weight".into();
        t.push(extra);
    });
    names(
        &load_err(),
        &bad,
        &["net.block9.qkv.weight", "not a weight of this architecture"],
    );
    rewrite(&good, &bad, |t, _| {
        let w = t
            .iter_mut()
            .find(|t| t.0 == "net.output.head.weight")
            .unwrap();
        w.3[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    names(
        &load_err(),
        &bad,
        &["net.output.head.weight", "non-finite", "index 1"],
    );
    rewrite(&good, &bad, |_, meta| {
        edit_header(meta, "probeact_bc", |h| h["config"]["heads"] = 3.into())
    });
    names(&load_err(), &bad, &["heads"]);
}

/// Regression: a BcPolicy tensor of the right size but the wrong shape said `shape mismatch in weight
/// output.head.weight` without the file.
#[test]
fn regression_bc_weight_shape_names_the_file() {
    let dir = scratch("weights_bc_shape");
    let good = bc_file(&dir);
    let bad = dir.join("bad.safetensors");
    rewrite(&good, &bad, |t, _| {
        let w = t
            .iter_mut()
            .find(|t| t.0 == "net.output.head.weight")
            .unwrap();
        w.2.reverse();
    });
    let e = BcPolicy::load(&bad, Device::Cpu).map(|_| ()).unwrap_err();
    names(&e, &bad, &["output.head.weight", "shape"]);
}
