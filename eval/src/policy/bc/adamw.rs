//! AdamW (Loshchilov & Hutter) with its moments in plain tensors, so a checkpoint can save and restore them and
//! a resumed run continues exactly where it stopped (tch's own optimisers keep their state inside libtorch).
//!
//! Per parameter `θ` with gradient `g`, at step `t` (1-based): `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`,
//! `θ ← θ − lr·(m/(1−β₁ᵗ)) / (√(v/(1−β₂ᵗ)) + ε) − lr·wd·θ`, the decay applied to tensors of rank ≥ 2 only
//! (matrices, convolution kernels, embedding tables), not to biases and norm scales.

use super::TorchContext;
use crate::error::{EvalError, Found};
use tch::{Kind, Tensor};

/// β₁ (PyTorch's default).
pub const BETA1: f64 = 0.9;
/// β₂ (PyTorch's default).
pub const BETA2: f64 = 0.999;
/// ε (PyTorch's default).
pub const ADAM_EPS: f64 = 1e-8;

/// The optimiser: parameters by name with their moments.
pub struct AdamW {
    params: Vec<(String, Tensor, Tensor, Tensor)>,
    step: u64,
    weight_decay: f64,
}

impl std::fmt::Debug for AdamW {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AdamW")
            .field("params", &self.params.len())
            .field("step", &self.step)
            .finish()
    }
}

impl AdamW {
    /// Zero moments for `params` (name, tensor; sorted by name for a stable file order).
    pub fn new(mut params: Vec<(String, Tensor)>, weight_decay: f64) -> Result<Self, EvalError> {
        params.sort_by(|a, b| a.0.cmp(&b.0));
        let params = params
            .into_iter()
            .map(|(n, p)| {
                let m = p.f_zeros_like().ctx("adamw init")?;
                let v = p.f_zeros_like().ctx("adamw init")?;
                Ok((n, p, m, v))
            })
            .collect::<Result<_, EvalError>>()?;
        Ok(Self {
            params,
            step: 0,
            weight_decay,
        })
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Clears every gradient.
    pub fn zero_grad(&mut self) {
        for (_, p, _, _) in &mut self.params {
            p.zero_grad();
        }
    }

    /// Global L2 norm of the gradients.
    pub fn grad_norm(&self) -> Result<f64, EvalError> {
        let mut sq = Vec::new();
        for (_, p, _, _) in &self.params {
            let g = p.grad();
            if g.defined() {
                sq.push(
                    g.f_to_kind(Kind::Float)
                        .and_then(|g| g.f_square())
                        .and_then(|g| g.f_sum(Kind::Float))
                        .ctx("grad norm")?,
                );
            }
        }
        if sq.is_empty() {
            return Ok(0.0);
        }
        Tensor::f_stack(&sq, 0)
            .and_then(|s| s.f_sum(Kind::Float))
            .and_then(|s| s.f_double_value(&[]))
            .map(f64::sqrt)
            .ctx("grad norm")
    }

    /// One update with learning rate `lr`, gradients first scaled by `grad_scale` (for clipping).
    pub fn step(&mut self, lr: f64, grad_scale: f64) -> Result<(), EvalError> {
        let _guard = tch::no_grad_guard();
        self.step += 1;
        let t = self.step as i32;
        let (bc1, bc2) = (1.0 - BETA1.powi(t), 1.0 - BETA2.powi(t));
        let ctx = "adamw step";
        for (_, p, m, v) in &mut self.params {
            let g = p.grad();
            if !g.defined() {
                continue;
            }
            let g = if grad_scale == 1.0 { g } else { g * grad_scale };
            let g2 = g.f_square().ctx(ctx)? * (1.0 - BETA2);
            m.f_mul_scalar_(BETA1)
                .and_then(|mut m| m.f_add_(&(&g * (1.0 - BETA1))))
                .map(drop)
                .ctx(ctx)?;
            v.f_mul_scalar_(BETA2)
                .and_then(|mut v| v.f_add_(&g2))
                .map(drop)
                .ctx(ctx)?;
            if self.weight_decay > 0.0 && p.dim() >= 2 {
                p.f_mul_scalar_(1.0 - lr * self.weight_decay)
                    .map(drop)
                    .ctx(ctx)?;
            }
            let denom = (&*v / bc2).f_sqrt().ctx(ctx)? + ADAM_EPS;
            let update = (&*m / bc1) / denom * lr;
            p.f_sub_(&update).map(drop).ctx(ctx)?;
        }
        Ok(())
    }

    /// The moments as `(name, m, v)`, and the step count, for a checkpoint.
    pub fn state(&self) -> (Vec<(&str, &Tensor, &Tensor)>, u64) {
        (
            self.params
                .iter()
                .map(|(n, _, m, v)| (n.as_str(), m, v))
                .collect(),
            self.step,
        )
    }

    /// Restores moments saved by [`AdamW::state`] (`get(name)` gives `(m, v)` as f32 values and shapes).
    pub fn restore(
        &mut self,
        step: u64,
        mut get: impl FnMut(&str) -> Result<(Vec<f32>, Vec<f32>, Vec<i64>), EvalError>,
    ) -> Result<(), EvalError> {
        let _guard = tch::no_grad_guard();
        for (name, p, m, v) in &mut self.params {
            let (mv, vv, shape) = get(name)?;
            if shape != p.size() {
                return Err(EvalError::Shape {
                    what: format!("optimiser state of {name}"),
                    expected: format!("{:?}", p.size()),
                    got: Found::Dims(shape),
                });
            }
            for (dst, src) in [(m, mv), (v, vv)] {
                let t = Tensor::from_slice(&src)
                    .f_view(shape.as_slice())
                    .ctx("adamw restore")?;
                dst.f_copy_(&t.f_to_device(dst.device()).ctx("adamw restore")?)
                    .ctx("adamw restore")?;
            }
        }
        self.step = step;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn minimises_a_quadratic_and_matches_the_closed_form_first_step() {
        tch::set_num_threads(1);
        let x = Tensor::from_slice(&[3.0f32, -2.0]).set_requires_grad(true);
        let mut opt = AdamW::new(vec![("x".into(), x.shallow_clone())], 0.0).unwrap();
        // First step of Adam moves every coordinate by lr · sign(g) (up to ε).
        opt.zero_grad();
        (&x * &x).sum(Kind::Float).backward();
        opt.step(0.1, 1.0).unwrap();
        let v = Vec::<f32>::try_from(&x).unwrap();
        assert!(
            (v[0] - 2.9).abs() < 1e-6 && (v[1] + 1.9).abs() < 1e-6,
            "{v:?}"
        );
        for _ in 0..300 {
            opt.zero_grad();
            (&x * &x).sum(Kind::Float).backward();
            opt.step(0.05, 1.0).unwrap();
        }
        let v = Vec::<f32>::try_from(&x).unwrap();
        assert!(v.iter().all(|c| c.abs() < 0.05), "{v:?}");
        assert_eq!(opt.steps(), 301);
    }

    #[test]
    fn decay_spares_vectors_and_shrinks_matrices() {
        tch::set_num_threads(1);
        let w = Tensor::ones([2, 2], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
        let b = Tensor::ones([2], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
        let mut opt = AdamW::new(
            vec![
                ("w".into(), w.shallow_clone()),
                ("b".into(), b.shallow_clone()),
            ],
            0.5,
        )
        .unwrap();
        opt.zero_grad();
        (w.sum(Kind::Float) * 0.0 + b.sum(Kind::Float) * 0.0).backward();
        opt.step(0.1, 1.0).unwrap();
        assert!((w.double_value(&[0, 0]) - 0.95).abs() < 1e-6);
        assert!((b.double_value(&[0]) - 1.0).abs() < 1e-6);
    }
}
