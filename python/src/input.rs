//! Checks on everything a caller hands the loop, so that bad input is an [`InputError`] naming the argument
//! before any component sees it (nothing downstream can then panic on it).

use nalgebra::Point3;
use probeact_probe::{HiddenState, Pooling, PortableProbe};

/// Input that the loop refuses, naming the argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// A vector of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// The argument.
        what: String,
        /// The length it must have.
        expected: usize,
        /// The length it had.
        got: usize,
    },
    /// NaN or an infinity where a finite number is required.
    #[error("{what}: value {value} at index {index} is not finite")]
    NonFinite {
        /// The argument.
        what: String,
        /// Flat index of the first offending value.
        index: usize,
        /// The value (NaN or ±inf).
        value: f64,
    },
    /// A value out of its range, or arguments that do not go together.
    #[error("{what}: {reason}")]
    Invalid {
        /// The argument.
        what: String,
        /// Why it is refused.
        reason: String,
    },
}

impl InputError {
    /// An [`InputError::Invalid`].
    pub fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            what: what.into(),
            reason: reason.into(),
        }
    }
}

/// The first non-finite value of `values` as an error naming `what`.
///
/// # Errors
/// [`InputError::NonFinite`].
pub fn finite(what: &str, values: &[f64]) -> Result<(), InputError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(InputError::NonFinite {
            what: what.into(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// `values` as a finite `[f64; N]`.
///
/// # Errors
/// [`InputError::Length`] or [`InputError::NonFinite`].
pub fn vector<const N: usize>(what: &str, values: &[f64]) -> Result<[f64; N], InputError> {
    let v: [f64; N] = values.try_into().map_err(|_| InputError::Length {
        what: what.into(),
        expected: N,
        got: values.len(),
    })?;
    finite(what, &v)?;
    Ok(v)
}

/// A finite point, metres.
///
/// # Errors
/// As [`vector`].
pub fn point(what: &str, values: &[f64]) -> Result<Point3<f64>, InputError> {
    vector::<3>(what, values).map(Point3::from)
}

/// Rows of three finite coordinates (detections), metres.
///
/// # Errors
/// As [`vector`], naming the row.
pub fn points(what: &str, rows: &[Vec<f64>]) -> Result<Vec<Point3<f64>>, InputError> {
    rows.iter()
        .enumerate()
        .map(|(i, r)| point(&format!("{what}[{i}]"), r))
        .collect()
}

/// A gripper width: finite and not negative, metres.
///
/// # Errors
/// [`InputError::NonFinite`] or [`InputError::Invalid`].
pub fn gripper_width(w: f64) -> Result<f64, InputError> {
    finite("gripper_width", &[w])?;
    if w < 0.0 {
        return Err(InputError::invalid(
            "gripper_width",
            format!("{w} m is negative"),
        ));
    }
    Ok(w)
}

/// Whether `probe` can read `h`: the pooled width is the probe's input width and the layout has what the
/// pooling reads. Checked before the step so that a hidden state of the wrong model is an error, not a
/// recorded probe fault on every step.
///
/// # Errors
/// [`InputError::Invalid`] naming `hidden`.
pub fn hidden_fits(probe: &PortableProbe, h: &HiddenState) -> Result<(), InputError> {
    let pooling = probe.config().pooling;
    let bad = |reason: String| InputError::invalid("hidden", reason);
    let width = pooling.output_dim(h.dim());
    if width != probe.feature_dim() {
        return Err(bad(format!(
            "{} tokens × {} pooled as {pooling} give {width} features; the probe reads {} \
             (a hidden state of another layer or model?)",
            h.tokens(),
            h.dim(),
            probe.feature_dim()
        )));
    }
    let layout = h.layout();
    match pooling {
        Pooling::ImgSpatial { grid } => match layout.images.first() {
            Some(img) if grid <= img.rows && grid <= img.cols => Ok(()),
            Some(img) => Err(bad(format!(
                "pooling {pooling} needs a patch grid of at least {grid}×{grid}; the layout's front camera has {}×{}",
                img.rows, img.cols
            ))),
            None => Err(bad(format!(
                "pooling {pooling} needs `layout` with the image tokens (images=[(start, rows, cols)])"
            ))),
        },
        Pooling::ImgMean => match layout.images.first() {
            Some(img) if !img.is_empty() => Ok(()),
            _ => Err(bad(format!(
                "pooling {pooling} needs `layout` with the image tokens (images=[(start, rows, cols)])"
            ))),
        },
        Pooling::LangMean => match layout.language {
            Some((_, len)) if len > 0 => Ok(()),
            _ => Err(bad(format!(
                "pooling {pooling} needs `layout` with the language tokens (language=(start, count))"
            ))),
        },
        Pooling::LastToken => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn lengths_and_non_finite_values_name_the_argument() {
        assert_eq!(
            vector::<3>("ee", &[1.0, 2.0, 3.0]).unwrap(),
            [1.0, 2.0, 3.0]
        );
        let e = vector::<7>("action", &[0.0; 6]).unwrap_err().to_string();
        assert_eq!(e, "action: expected 7 values, got 6");
        let e = point("ee", &[0.0, f64::NAN, 0.0]).unwrap_err().to_string();
        assert_eq!(e, "ee: value NaN at index 1 is not finite");
        let e = points("detections", &[vec![0.0; 3], vec![0.0; 2]])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "detections[1]: expected 3 values, got 2");
        assert!(gripper_width(-0.01).is_err() && gripper_width(f64::INFINITY).is_err());
        assert_eq!(gripper_width(0.04).unwrap(), 0.04);
    }
}
