//! Tests of hidden states and poolings.
#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;

fn grid_state(rows: usize, cols: usize, dim: usize, extra: usize) -> HiddenState {
    let tokens = rows * cols + extra;
    let data: Vec<f32> = (0..tokens * dim)
        .map(|i| (i % 97) as f32 * 0.25 - 3.0)
        .collect();
    let layout = TokenLayout {
        images: vec![ImageTokens {
            start: 0,
            rows,
            cols,
        }],
        language: (extra > 0).then_some((rows * cols, extra)),
    };
    HiddenState::new(tokens, dim, data, layout).unwrap()
}

#[test]
fn img_spatial_averages_blocks_of_a_16x16_grid() {
    let h = grid_state(16, 16, 3, 5);
    let v = Pooling::ImgSpatial { grid: 4 }.pool(&h).unwrap();
    assert_eq!(v.len(), 48);
    // Cell (1, 2) covers rows 4..8 and columns 8..12.
    let mut want = [0.0f64; 3];
    for r in 4..8 {
        for c in 8..12 {
            for (d, w) in want.iter_mut().enumerate() {
                *w += f64::from(h.data()[(r * 16 + c) * 3 + d]) / 16.0;
            }
        }
    }
    for d in 0..3 {
        assert!((f64::from(v[(4 + 2) * 3 + d]) - want[d]).abs() < 1e-5);
    }
}

#[test]
fn lang_mean_and_last_token_read_the_right_tokens() {
    let h = grid_state(2, 2, 2, 3);
    assert_eq!(
        Pooling::LastToken.pool(&h).unwrap(),
        h.data()[12..14].to_vec()
    );
    let lm = Pooling::LangMean.pool(&h).unwrap();
    let want0 = (h.data()[8] + h.data()[10] + h.data()[12]) / 3.0;
    assert!((lm[0] - want0).abs() < 1e-6);
}

#[test]
fn missing_layout_parts_are_errors() {
    let h = HiddenState::new(2, 2, vec![0.0; 4], TokenLayout::default()).unwrap();
    assert!(matches!(
        Pooling::ImgMean.pool(&h),
        Err(ProbeError::Layout { .. })
    ));
    assert!(matches!(
        Pooling::LangMean.pool(&h),
        Err(ProbeError::Layout { .. })
    ));
    assert!(Pooling::LastToken.pool(&h).is_ok());
    let g = grid_state(2, 2, 1, 0);
    assert!(matches!(
        Pooling::ImgSpatial { grid: 3 }.pool(&g),
        Err(ProbeError::Layout { .. })
    ));
}

#[test]
fn bad_hidden_states_are_rejected() {
    assert!(HiddenState::new(2, 2, vec![0.0; 3], TokenLayout::default()).is_err());
    assert!(HiddenState::new(1, 2, vec![0.0, f32::NAN], TokenLayout::default()).is_err());
    let layout = TokenLayout {
        images: vec![ImageTokens {
            start: 1,
            rows: 2,
            cols: 2,
        }],
        language: None,
    };
    assert!(HiddenState::new(4, 1, vec![0.0; 4], layout).is_err());
}

/// Regression: `tokens × dim` and the layout's `start + rows × cols` were unchecked products and sums, so
/// sizes from a server reply or a file could overflow (a panic in debug builds, a wrong check in release).
#[test]
fn regression_hidden_state_size_overflow() {
    let e = HiddenState::new(usize::MAX / 2, 3, vec![0.0; 6], TokenLayout::default()).unwrap_err();
    assert!(
        matches!(&e, ProbeError::Shape { got, .. } if got.contains("overflows")),
        "{e}"
    );
    // 2^63 × 2 would wrap to 0, the length of an empty buffer.
    let wraps = (usize::MAX / 2) + 1;
    assert!(HiddenState::new(wraps, 2, vec![], TokenLayout::default()).is_err());
    let image = |start, rows, cols| TokenLayout {
        images: vec![ImageTokens { start, rows, cols }],
        language: None,
    };
    for layout in [
        image(1, usize::MAX, 2),
        image(usize::MAX, 1, 1),
        TokenLayout {
            images: vec![],
            language: Some((3, usize::MAX)),
        },
    ] {
        let e = HiddenState::new(4, 1, vec![0.0; 4], layout.clone()).unwrap_err();
        assert!(matches!(e, ProbeError::Shape { .. }), "{layout:?}: {e}");
    }
    // A grid no layout can hold is a layout error before anything is allocated.
    let h = grid_state(2, 2, 3, 0);
    let huge = Pooling::ImgSpatial { grid: 1 << 40 };
    assert_eq!(huge.output_dim(3), usize::MAX);
    assert!(matches!(huge.pool(&h), Err(ProbeError::Layout { .. })));
    assert!(matches!(
        Pooling::ImgSpatial { grid: 0 }.pool(&h),
        Err(ProbeError::Layout { .. })
    ));
}

proptest! {
    /// Pooling a constant grid gives the constant back, for every grid size and shape.
    #[test]
    fn pooling_preserves_constants(rows in 1usize..9, cols in 1usize..9, g in 1usize..5, c in -5.0f32..5.0) {
        prop_assume!(g <= rows && g <= cols);
        let layout = TokenLayout { images: vec![ImageTokens { start: 0, rows, cols }], language: None };
        let h = HiddenState::new(rows * cols, 2, vec![c; rows * cols * 2], layout).unwrap();
        for v in (Pooling::ImgSpatial { grid: g }).pool(&h).unwrap() {
            prop_assert!((v - c).abs() < 1e-5);
        }
    }

    /// Adaptive bins cover every row exactly when the grid divides the size, and never miss a row.
    #[test]
    fn bins_cover_the_axis(n in 1usize..40, g in 1usize..10) {
        prop_assume!(g <= n);
        let mut covered = vec![false; n];
        for i in 0..g {
            let (a, b) = bin(i, g, n);
            prop_assert!(a < b && b <= n);
            covered[a..b].iter_mut().for_each(|c| *c = true);
        }
        prop_assert!(covered.iter().all(|c| *c));
    }
}
