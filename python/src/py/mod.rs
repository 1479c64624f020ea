//! The PyO3 module `probeact._probeact` (feature `python`). `probeact/__init__.py` re-exports it; the
//! docstrings here are what `help()` shows and `probeact/_probeact.pyi` repeats for editors.

mod components;
mod convert;
mod errors;

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::PyArray1;
use probeact_loop::InterventionConfig;
use probeact_probe::{PortableProbe, TokenLayout};
use pyo3::prelude::*;

use crate::input::InputError;
use crate::session::{RawStep, Session};

/// The ProbeAct chain of one control step: probe → tracker → state machine → escalation → CBF filter.
///
/// Intervention(probe=None, config=None, *, config_toml=None, subtasks=1, layout=None)
///
/// probe: path of a probe file (`probeact train-probe`), read without libtorch; None when every step
///     passes its own `detections`.
/// config: path of the intervention TOML the Rust loop reads (`probeact config --defaults` writes one);
///     config_toml: the same as text. Neither: the defaults.
/// subtasks: pick-and-place pairs in the episode (`reset` starts a new one).
/// layout: where the tokens of a hidden state sit, for image and language poolings:
///     {"images": [(start, rows, cols)], "language": (start, count)}. A last-token probe needs none.
#[pyclass(module = "probeact._probeact", name = "Intervention")]
pub struct PyIntervention {
    session: Mutex<Session>,
}

#[pymethods]
impl PyIntervention {
    #[new]
    #[pyo3(signature = (probe=None, config=None, *, config_toml=None, subtasks=1, layout=None))]
    fn new(
        py: Python<'_>,
        probe: Option<PathBuf>,
        config: Option<PathBuf>,
        config_toml: Option<&str>,
        subtasks: usize,
        layout: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let config = match (config, config_toml) {
            (Some(_), Some(_)) => {
                return Err(errors::input(InputError::invalid(
                    "config, config_toml",
                    "give the config as a path or as text, not both",
                )))
            }
            (Some(path), None) => InterventionConfig::load(&path).map_err(errors::config)?,
            (None, Some(text)) => {
                InterventionConfig::from_toml(text, "config_toml").map_err(errors::config)?
            }
            (None, None) => InterventionConfig::default(),
        };
        let layout = match layout {
            Some(l) => token_layout(l)?,
            None => TokenLayout::default(),
        };
        let probe = match probe {
            Some(path) => Some(
                py.detach(|| PortableProbe::load(&path))
                    .map_err(errors::probe)?,
            ),
            None => None,
        };
        let session = Session::new(probe, config, subtasks, layout).map_err(errors::config)?;
        Ok(Self {
            session: Mutex::new(session),
        })
    }

    /// One control step. Returns (action, record): the 7-D action to execute (float64 array) and the
    /// step's record as a dict (the Rust `StepRecord`, as `probeact eval --trace` writes it under
    /// `record`).
    ///
    /// action: the policy's proposed action, 7 values (translation, rotation, gripper; LIBERO convention).
    /// ee: end-effector position, metres, 3 values. gripper_width: metres.
    /// hidden: this step's hidden state, a float32 numpy array (tokens, dim), read by the probe; or
    /// detections: the caller's own object positions, rows of 3 (metres); neither: no new frame (a step
    /// inside an action chunk). place_target, true_target: the subtask's placement target and true grasp
    /// target (the ρ_clear flush), metres, when known.
    ///
    /// Raises InputError for a wrong length or shape, NaN or infinity, a negative width, both perceptions,
    /// or a hidden state the probe cannot read. The GIL is released while the chain runs.
    #[pyo3(signature = (action, ee, gripper_width, *, hidden=None, detections=None, place_target=None, true_target=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
        ee: &Bound<'py, PyAny>,
        gripper_width: f64,
        hidden: Option<&Bound<'py, PyAny>>,
        detections: Option<&Bound<'py, PyAny>>,
        place_target: Option<&Bound<'py, PyAny>>,
        true_target: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyAny>)> {
        let action = convert::floats(action, "action")?;
        let ee = convert::floats(ee, "ee")?;
        let hidden = hidden.map(convert::hidden).transpose()?;
        let detections = detections
            .map(|d| convert::rows(d, "detections"))
            .transpose()?;
        let place_target = place_target
            .map(|p| convert::floats(p, "place_target"))
            .transpose()?;
        let true_target = true_target
            .map(|p| convert::floats(p, "true_target"))
            .transpose()?;
        let session = self.session.get_mut().map_err(errors::other)?;
        let checked = session
            .check(RawStep {
                action: &action,
                ee: &ee,
                gripper_width,
                hidden,
                detections: detections.as_deref(),
                place_target: place_target.as_deref(),
                true_target: true_target.as_deref(),
            })
            .map_err(errors::input)?;
        let (executed, record) = py.detach(|| session.step(&checked));
        Ok((
            PyArray1::from_slice(py, &executed),
            convert::serde_to_py(py, &record)?,
        ))
    }

    /// A new episode of `subtasks` pick-and-place pairs: tracker, state machine, escalation and subtask
    /// pointer back to their initial state.
    #[pyo3(signature = (subtasks=1))]
    fn reset(&mut self, subtasks: usize) -> PyResult<()> {
        self.session
            .get_mut()
            .map_err(errors::other)?
            .reset(subtasks);
        Ok(())
    }

    /// The current subtask index (the number of Placed events so far).
    #[getter]
    fn subtask(&self) -> PyResult<usize> {
        Ok(self.lock()?.chain().subtask())
    }

    /// Whether a failure was recorded this episode (before that, every action passes through untouched).
    #[getter]
    fn fired(&self) -> PyResult<bool> {
        Ok(self.lock()?.chain().fired())
    }

    /// The configuration in force, as a dict ([intervention], [tracker], [fsm], [cbf]).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::serde_to_py(py, self.lock()?.config())
    }

    /// The probe file's header (config, widths, provenance) as a dict, or None without a probe.
    #[getter]
    fn probe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match self.lock()?.probe() {
            Some(p) => convert::serde_to_py(py, p.header()),
            None => Ok(py.None().into_bound(py)),
        }
    }

    fn __repr__(&self) -> PyResult<String> {
        let s = self.lock()?;
        Ok(format!(
            "Intervention(probe={}, filter={:?}, gate={:?}, subtask={})",
            s.probe()
                .map(|p| p.config().pooling.to_string())
                .unwrap_or_else(|| "None".into()),
            s.config().intervention.filter,
            s.config().intervention.gate,
            s.chain().subtask()
        ))
    }
}

impl PyIntervention {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Session>> {
        self.session.lock().map_err(errors::other)
    }
}

/// A `layout` argument as a `TokenLayout`.
fn token_layout(obj: &Bound<'_, PyAny>) -> PyResult<TokenLayout> {
    let json = convert::from_py(obj, "layout")?;
    serde_json::from_value(json).map_err(|e| {
        errors::input(InputError::invalid(
            "layout",
            format!("{e} (expected {{\"images\": [(start, rows, cols)], \"language\": (start, count)}})"),
        ))
    })
}

/// The default intervention config as TOML, every key with its unit: the file `config=` reads.
#[pyfunction]
fn default_config() -> PyResult<String> {
    InterventionConfig::default()
        .to_annotated_toml()
        .map_err(errors::config)
}

#[pymodule]
fn _probeact(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyIntervention>()?;
    m.add_class::<components::PyProbe>()?;
    m.add_class::<components::PyTracker>()?;
    m.add_class::<components::PyClosedForm>()?;
    m.add_class::<components::PyQpFilter>()?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    Ok(())
}
