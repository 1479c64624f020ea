//! The chain's parts on their own: the probe, the tracker and the two CBF filters.

use std::path::PathBuf;
use std::sync::Mutex;

use nalgebra::Vector3;
use numpy::PyArray1;
use probeact_cbf::{CbfConfig, ClosedForm, QpFilter, SafetyFilter, Zone};
use probeact_probe::{Detection, HiddenState, PortableProbe, Probe};
use probeact_tracker::{HungarianTracker, Track, Tracker, TrackerConfig};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::{convert, errors, token_layout};
use crate::input::{self, InputError};

/// A trained probe file, run in plain Rust (f32, CPU; no libtorch): hidden state → object positions.
///
/// Probe(path)
#[pyclass(module = "probeact._probeact", name = "Probe", frozen)]
pub struct PyProbe {
    probe: PortableProbe,
}

#[pymethods]
impl PyProbe {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let probe = py
            .detach(|| PortableProbe::load(&path))
            .map_err(errors::probe)?;
        Ok(Self { probe })
    }

    /// Detections of a hidden state (float32 array (tokens, dim)): a list of {"position": [x, y, z],
    /// "confidence": c}, metres. Only those at or above the probe's threshold unless all_slots=True.
    /// layout: as Intervention's (image and language poolings need it).
    #[pyo3(signature = (hidden, *, layout=None, all_slots=false))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        hidden: &Bound<'py, PyAny>,
        layout: Option<&Bound<'py, PyAny>>,
        all_slots: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        let (tokens, dim, data) = convert::hidden(hidden)?;
        let layout = layout.map(token_layout).transpose()?.unwrap_or_default();
        let h = HiddenState::new(tokens, dim, data, layout).map_err(errors::probe)?;
        input::hidden_fits(&self.probe, &h).map_err(errors::input)?;
        let detections = py
            .detach(|| {
                if all_slots {
                    self.probe
                        .config()
                        .pooling
                        .pool(&h)
                        .and_then(|f| self.probe.predict_slots(&f))
                } else {
                    self.probe.predict(&h)
                }
            })
            .map_err(errors::probe)?;
        detections_to_py(py, &detections)
    }

    /// Detections of an already pooled feature vector (1-D, feature_dim values).
    #[pyo3(signature = (features, *, all_slots=false))]
    fn predict_features<'py>(
        &self,
        py: Python<'py>,
        features: &Bound<'py, PyAny>,
        all_slots: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        let f: Vec<f32> = convert::floats(features, "features")?
            .into_iter()
            .map(|v| v as f32)
            .collect();
        let detections = if all_slots {
            self.probe.predict_slots(&f)
        } else {
            self.probe.predict_features(&f)
        }
        .map_err(errors::probe)?;
        detections_to_py(py, &detections)
    }

    /// Length of the pooled feature vector the probe reads.
    #[getter]
    fn feature_dim(&self) -> usize {
        self.probe.feature_dim()
    }

    /// The policy layer the probe was trained on (None when not recorded).
    #[getter]
    fn layer(&self) -> Option<u32> {
        self.probe.config().layer
    }

    /// The pooling, as `probeact train-probe` names it (`last`, `img-mean`, `img-spatial-4x4`, ...).
    #[getter]
    fn pooling(&self) -> String {
        self.probe.config().pooling.to_string()
    }

    /// The file's header (config, widths, provenance) as a dict.
    #[getter]
    fn header<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::serde_to_py(py, self.probe.header())
    }

    fn __repr__(&self) -> String {
        format!(
            "Probe(layer={:?}, pooling={}, feature_dim={})",
            self.probe.config().layer,
            self.probe.config().pooling,
            self.probe.feature_dim()
        )
    }
}

fn detections_to_py<'py>(py: Python<'py>, d: &[Detection]) -> PyResult<Bound<'py, PyList>> {
    let items = d
        .iter()
        .map(|d| {
            let o = PyDict::new(py);
            o.set_item("position", [d.position.x, d.position.y, d.position.z])?;
            o.set_item("confidence", d.confidence)?;
            Ok(o)
        })
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, items)
}

/// Online Hungarian identity tracking with a spatial gate (§3.2).
///
/// Tracker(**config): gate (m per frame, default 0.12), max_misses (frames, 3), widen_gate_when_coasting
/// (True), smoothing (0..1, 0). The Intervention's own tracker uses the config file's [tracker] section.
#[pyclass(module = "probeact._probeact", name = "Tracker")]
pub struct PyTracker {
    tracker: Mutex<HungarianTracker>,
    config: TrackerConfig,
}

#[pymethods]
impl PyTracker {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let config: TrackerConfig = match config {
            Some(c) => serde_json::from_value(convert::from_py(c.as_any(), "config")?)
                .map_err(|e| errors::input(InputError::invalid("Tracker", e.to_string())))?,
            None => TrackerConfig::default(),
        };
        let tracker = HungarianTracker::new(config).map_err(errors::other)?;
        Ok(Self {
            tracker: Mutex::new(tracker),
            config,
        })
    }

    /// One frame of detections (rows of 3, metres, any order) → every live track, sorted by id: a list
    /// of {"id", "position", "hits", "misses", "detection" (row index or None), "seen"}.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        detections: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyList>> {
        let rows = convert::rows(detections, "detections")?;
        let points = input::points("detections", &rows).map_err(errors::input)?;
        let tracker = self.tracker.get_mut().map_err(errors::other)?;
        tracks_to_py(py, tracker.update(&points))
    }

    /// The live tracks after the last update (as `update` returns them).
    #[getter]
    fn tracks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let tracker = self.tracker.lock().map_err(errors::other)?;
        tracks_to_py(py, tracker.tracks())
    }

    /// Drops every track (identities are never reused).
    fn clear_tracks(&mut self) -> PyResult<()> {
        self.tracker
            .get_mut()
            .map_err(errors::other)?
            .clear_tracks();
        Ok(())
    }

    /// Back to the initial state.
    fn reset(&mut self) -> PyResult<()> {
        self.tracker.get_mut().map_err(errors::other)?.reset();
        Ok(())
    }

    /// The configuration, as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::serde_to_py(py, &self.config)
    }
}

fn tracks_to_py<'py>(py: Python<'py>, tracks: &[Track]) -> PyResult<Bound<'py, PyList>> {
    let items = tracks
        .iter()
        .map(|t| {
            let o = PyDict::new(py);
            o.set_item("id", t.id)?;
            o.set_item("position", [t.position.x, t.position.y, t.position.z])?;
            o.set_item("hits", t.hits)?;
            o.set_item("misses", t.misses)?;
            o.set_item("detection", t.detection)?;
            o.set_item("seen", t.is_seen())?;
            Ok(o)
        })
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, items)
}

/// `filter(x, u, zones)` for either filter: checked input, the GIL released while it solves.
fn run_filter<'py>(
    py: Python<'py>,
    filter: &mut impl SafetyFilter,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    zones: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let x = input::point("x", &convert::floats(x, "x")?).map_err(errors::input)?;
    let u =
        Vector3::from(input::vector::<3>("u", &convert::floats(u, "u")?).map_err(errors::input)?);
    let zones = parse_zones(zones)?;
    let out = py
        .detach(|| filter.filter(&x, &u, &zones))
        .map_err(errors::other)?;
    Ok(PyArray1::from_slice(py, out.as_slice()))
}

/// `zones`: a list of (center, radius) pairs or {"center": [x, y, z], "radius": r} dicts, metres.
fn parse_zones(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Zone>> {
    let json = convert::from_py(obj, "zones")?;
    let zones: Vec<Zone> = serde_json::from_value(json).map_err(|e| {
        errors::input(InputError::invalid(
            "zones",
            format!("{e} (expected a list of (center, radius) or {{\"center\", \"radius\"}})"),
        ))
    })?;
    zones
        .into_iter()
        .enumerate()
        .map(|(i, z)| {
            Zone::new(z.center, z.radius).map_err(|e| {
                errors::input(InputError::invalid(format!("zones[{i}]"), e.to_string()))
            })
        })
        .collect()
}

/// A pyclass around one of the cbf crate's filters: `Name(gamma=10.0)`, `.filter(x, u, zones)`, `.gamma`.
macro_rules! filter_class {
    ($py:ident, $rust:ident, $name:literal, $doc:literal, $filter_doc:literal) => {
        #[doc = $doc]
        ///
        #[doc = concat!($name, "(gamma=10.0): the CBF rate, action units per metre (the config's cbf.gamma).")]
        #[pyclass(module = "probeact._probeact", name = $name)]
        pub struct $py {
            filter: $rust,
        }

        #[pymethods]
        impl $py {
            #[new]
            #[pyo3(signature = (gamma=CbfConfig::default().gamma))]
            fn new(gamma: f64) -> PyResult<Self> {
                Ok(Self {
                    filter: $rust::new(gamma).map_err(errors::other)?,
                })
            }

            #[doc = $filter_doc]
            fn filter<'py>(
                &mut self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                u: &Bound<'py, PyAny>,
                zones: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                run_filter(py, &mut self.filter, x, u, zones)
            }

            /// The CBF rate.
            #[getter]
            fn gamma(&self) -> f64 {
                self.filter.gamma()
            }
        }
    };
}

filter_class!(
    PyClosedForm,
    ClosedForm,
    "ClosedForm",
    "The closed-form CBF filter (Eq. 2), zones applied in sequence.",
    "The filtered translation (3 values, action units) for end effector x (metres), the policy's \
     translation u and the zones: u itself when already safe, else the minimal change."
);

filter_class!(
    PyQpFilter,
    QpFilter,
    "QpFilter",
    "The CBF filter as one QP over all zones (Clarabel).",
    "As ClosedForm.filter, solved jointly over all zones."
);
