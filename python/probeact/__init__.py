"""ProbeAct: runtime failure recovery for VLA robot policies, in-process.

Wrap a policy's step in :class:`Intervention`: it reads the policy's hidden state with a trained probe (or
takes your own detections), tracks the objects, watches the gripper for empty grasps, drops and placements,
and, when a failure repeats, bends the proposed translation away from the failure spot with a CBF filter.
Nothing touches the policy's weights. The Rust implementation (ProbeAct-rs) runs with the GIL released.

The parts alone: :class:`Probe`, :class:`Tracker`, :class:`ClosedForm`, :class:`QpFilter`.
"""

from ._errors import (
    ConfigError,
    InputError,
    MissingFileError,
    ProbeActError,
    ProbeFileError,
)
from ._probeact import (
    ClosedForm,
    Intervention,
    Probe,
    QpFilter,
    Tracker,
    __version__,
    default_config,
)

__all__ = [
    "ClosedForm",
    "ConfigError",
    "InputError",
    "Intervention",
    "MissingFileError",
    "Probe",
    "ProbeActError",
    "ProbeFileError",
    "QpFilter",
    "Tracker",
    "__version__",
    "default_config",
]
