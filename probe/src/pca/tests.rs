//! Tests of the streaming randomized-SVD PCA.
#![allow(clippy::unwrap_used)]
use super::*;

/// `n × d` data = offset + Σ_j s_j a_ij u_j + noise, with orthonormal `u_j` (a planted subspace).
fn planted(n: usize, d: usize, sv: &[f64], noise: f64, seed: u64) -> (Vec<f32>, Tensor) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut g =
        |len: usize| -> Vec<f64> { (0..len).map(|_| StandardNormal.sample(&mut rng)).collect() };
    let basis = Tensor::from_slice(&g(d * sv.len())).view([d as i64, sv.len() as i64]);
    let (u, _) = Tensor::linalg_qr(&basis, "reduced");
    let u = u.to_kind(Kind::Float);
    let coeff = Tensor::from_slice(&g(n * sv.len()))
        .view([n as i64, sv.len() as i64])
        .to_kind(Kind::Float);
    let scale = Tensor::from_slice(&sv.iter().map(|s| *s as f32).collect::<Vec<_>>());
    let offset = Tensor::from_slice(&g(d)).to_kind(Kind::Float) * 3.0;
    let noise_t = Tensor::from_slice(&g(n * d))
        .view([n as i64, d as i64])
        .to_kind(Kind::Float)
        * noise;
    let x = (coeff * scale).matmul(&u.tr()) + offset + noise_t;
    (Vec::<f32>::try_from(x.flatten(0, -1)).unwrap(), u)
}

#[test]
fn recovers_a_planted_subspace_and_matches_exact_svd() {
    tch::set_num_threads(1);
    let (n, d, sv) = (400, 60, [10.0, 8.0, 6.0, 4.0, 3.0]);
    let (x, u) = planted(n, d, &sv, 0.01, 1);
    let cfg = PcaConfig {
        n_components: 5,
        ..PcaConfig::default()
    };
    let pca = Pca::fit(&mut SliceRows::new(&x, d, 64).unwrap(), &cfg, Device::Cpu).unwrap();
    // Every fitted axis lies in the planted subspace: ‖Uᵀv‖ ≈ 1.
    let inside = pca
        .components()
        .matmul(&u)
        .square()
        .sum_dim_intlist(1, false, Kind::Float);
    for v in Vec::<f32>::try_from(inside).unwrap() {
        assert!(
            v > 0.9999,
            "component leaves the planted subspace: ‖Uᵀv‖² = {v}"
        );
    }
    // Against an exact SVD of the centred data: same axes (up to sign) and variances.
    let xt = Tensor::from_slice(&x)
        .view([n as i64, d as i64])
        .to_kind(Kind::Double);
    let xc = &xt - xt.mean_dim(0, true, Kind::Double);
    // Exact reference: eigendecomposition of the f64 scatter matrix (eigenvalues ascending).
    let (evals, evecs) = xc.tr().matmul(&xc).linalg_eigh("L");
    let cos = pca.components().to_kind(Kind::Double).matmul(&evecs).abs();
    for j in 0..5 {
        let col = d as i64 - 1 - j;
        assert!((cos.double_value(&[j, col]) - 1.0).abs() < 1e-5);
        let exact = evals.double_value(&[col]) / (n - 1) as f64;
        assert!((pca.explained_variance()[j as usize] / exact - 1.0).abs() < 1e-5);
    }
}

#[test]
fn block_size_does_not_change_the_fit_and_the_seed_fixes_it() {
    tch::set_num_threads(1);
    let (x, _) = planted(300, 40, &[5.0, 4.0, 3.0], 0.05, 2);
    let cfg = PcaConfig {
        n_components: 3,
        ..PcaConfig::default()
    };
    let a = Pca::fit(&mut SliceRows::new(&x, 40, 7).unwrap(), &cfg, Device::Cpu).unwrap();
    let b = Pca::fit(&mut SliceRows::new(&x, 40, 300).unwrap(), &cfg, Device::Cpu).unwrap();
    let c = Pca::fit(&mut SliceRows::new(&x, 40, 7).unwrap(), &cfg, Device::Cpu).unwrap();
    let diff = (a.components() - b.components())
        .abs()
        .max()
        .double_value(&[]);
    assert!(diff < 1e-4, "block size changed components by {diff}");
    assert!(
        a.components().equal(c.components()),
        "same seed and blocks must be bit-identical"
    );
    // transform centres: the mean row maps to zero.
    let z = a.transform(a.mean()).unwrap().abs().max().double_value(&[]);
    assert!(z < 1e-4);
}

#[test]
fn bad_inputs_are_errors() {
    let x = vec![0.0f32; 20];
    let cfg = PcaConfig {
        n_components: 5,
        ..PcaConfig::default()
    };
    assert!(matches!(
        Pca::fit(&mut SliceRows::new(&x, 4, 2).unwrap(), &cfg, Device::Cpu),
        Err(ProbeError::Config { .. })
    ));
    let mut y = vec![1.0f32; 40];
    y[17] = f32::NAN;
    let cfg = PcaConfig {
        n_components: 2,
        ..PcaConfig::default()
    };
    assert!(matches!(
        Pca::fit(&mut SliceRows::new(&y, 4, 3).unwrap(), &cfg, Device::Cpu),
        Err(ProbeError::NonFinite { index: 5, .. })
    ));
    assert!(SliceRows::new(&y[..39], 4, 3).is_err());
}

/// `n × d` rows drawn from `distinct` fixed rows in turn: rank `distinct − 1` once centred.
fn repeated_rows(n: usize, d: usize, distinct: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows: Vec<Vec<f32>> = (0..distinct)
        .map(|_| {
            (0..d)
                .map(|_| 0.3 * Distribution::<f32>::sample(&StandardNormal, &mut rng) + 0.1)
                .collect()
        })
        .collect();
    (0..n).flat_map(|i| rows[i % distinct].clone()).collect()
}

/// Regression: constant rows (layer 0's last token) made `linalg.eigh` fail with a raw libtorch error, and
/// rows of rank 1 (two instructions' language means) gave 7 of 8 components of rounding noise. Both are now
/// [`ProbeError::Rank`] naming the rank.
#[test]
fn regression_pca_rank_below_components() {
    tch::set_num_threads(1);
    let cfg = |k| PcaConfig {
        n_components: k,
        ..PcaConfig::default()
    };
    let fit =
        |x: &[f32], d, k| Pca::fit(&mut SliceRows::new(x, d, 16).unwrap(), &cfg(k), Device::Cpu);
    let constant = vec![1.5f32; 40 * 30];
    match fit(&constant, 30, 8) {
        Err(ProbeError::Rank {
            rows: 40,
            dim: 30,
            rank: 0,
            n_components: 8,
        }) => {}
        other => panic!("{:?}", other.map(|p| p.explained_variance().to_vec())),
    }
    let two = repeated_rows(40, 512, 2, 9);
    let e = fit(&two, 512, 36).unwrap_err();
    assert!(matches!(e, ProbeError::Rank { rank: 1, .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("rank 1") && text.contains("n_components 36") && text.contains("40×512"),
        "{text}"
    );
    // As many components as the rank: fine.
    let one = fit(&two, 512, 1).unwrap();
    assert!(one.explained_variance()[0] > 1.0);
    // Full-rank data with small trailing variance are not flagged.
    let (noisy, _) = planted(40, 30, &[5.0, 4.0, 3.0], 1e-3, 4);
    let p = fit(&noisy, 30, 8).unwrap();
    assert!(p.explained_variance()[7] > 0.0);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
    /// Noise-free data of planted rank r fit k ≤ r components and refuse k > r, naming r.
    #[test]
    fn planted_rank_is_detected(r in 1usize..6, k in 1usize..10, seed in 0u64..1000) {
        tch::set_num_threads(1);
        let sv: Vec<f64> = (0..r).map(|i| 6.0 - i as f64).collect();
        let (x, _) = planted(50, 24, &sv, 0.0, seed);
        let cfg = PcaConfig { n_components: k, ..PcaConfig::default() };
        let got = Pca::fit(&mut SliceRows::new(&x, 24, 16).unwrap(), &cfg, Device::Cpu);
        if k <= r {
            proptest::prop_assert!(got.is_ok(), "{:?}", got.err());
        } else {
            let ok = matches!(got, Err(ProbeError::Rank { rank, .. }) if rank == r);
            proptest::prop_assert!(ok, "r {} k {}: {:?}", r, k, got.err());
        }
    }
}
