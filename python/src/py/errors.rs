//! Rust errors as the package's Python exceptions (defined in `probeact/_errors.py`), the Rust message kept
//! whole.

use std::io::ErrorKind;

use probeact_loop::LoopError;
use probeact_probe::ProbeError;
use pyo3::PyErr;

use crate::input;

pyo3::import_exception!(probeact._errors, ProbeActError);
pyo3::import_exception!(probeact._errors, InputError);
pyo3::import_exception!(probeact._errors, ConfigError);
pyo3::import_exception!(probeact._errors, ProbeFileError);
pyo3::import_exception!(probeact._errors, MissingFileError);

/// Bad caller input.
pub fn input(e: input::InputError) -> PyErr {
    InputError::new_err(e.to_string())
}

/// A config that does not load.
pub fn config(e: LoopError) -> PyErr {
    match &e {
        LoopError::Io { source, .. } if source.kind() == ErrorKind::NotFound => {
            MissingFileError::new_err(e.to_string())
        }
        LoopError::Io { .. } | LoopError::Format { .. } | LoopError::Config { .. } => {
            ConfigError::new_err(e.to_string())
        }
        _ => ProbeActError::new_err(e.to_string()),
    }
}

/// A probe file that does not load, or a probe that cannot read its input.
pub fn probe(e: ProbeError) -> PyErr {
    match &e {
        ProbeError::Io { source, .. } if source.kind() == ErrorKind::NotFound => {
            MissingFileError::new_err(e.to_string())
        }
        ProbeError::Io { .. } | ProbeError::Format { .. } => ProbeFileError::new_err(e.to_string()),
        ProbeError::Shape { .. } | ProbeError::NonFinite { .. } | ProbeError::Layout { .. } => {
            InputError::new_err(e.to_string())
        }
        _ => ProbeActError::new_err(e.to_string()),
    }
}

/// Any other component error (tracker, filter, zone): bad parameters or input.
pub fn other(e: impl std::fmt::Display) -> PyErr {
    InputError::new_err(e.to_string())
}
