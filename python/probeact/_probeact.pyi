"""Type stubs of the Rust extension module (python/src/py/). Units: metres for positions and widths, action
units for actions (LIBERO's OSC: 1 unit = 0.05 m of commanded displacement per 20 Hz step)."""

import os
from typing import Any, Mapping, Optional, Sequence, Tuple, TypedDict, Union, final

import numpy as np
import numpy.typing as npt

__all__ = ["ClosedForm", "Intervention", "Probe", "QpFilter", "Tracker", "__version__", "default_config"]

__version__: str

_Path = Union[str, "os.PathLike[str]"]
_Vec = Union[Sequence[float], npt.NDArray[np.floating[Any]]]
_Rows = Union[Sequence[Sequence[float]], npt.NDArray[np.floating[Any]]]
_Zone = Union[Tuple[Sequence[float], float], Mapping[str, Any]]

class Layout(TypedDict, total=False):
    """Where a hidden state's tokens sit: image blocks as (start, rows, cols), index 0 the front camera the
    image poolings read; the language tokens as (start, count)."""

    images: Sequence[Tuple[int, int, int]]
    language: Optional[Tuple[int, int]]

class TrackRecord(TypedDict):
    id: int
    position: list[float]
    seen: bool

class StepFault(TypedDict):
    stage: str  # "probe" | "escalation" | "flush" | "filter"
    message: str

class StepRecord(TypedDict):
    """One control step: the Rust `StepRecord`, as a line of `probeact eval --trace` holds it under `record`."""

    detections: list[list[float]]
    tracks: list[TrackRecord]
    phase: str  # "PreGrasp" | "Grasping" | "Transporting"
    target: Optional[int]
    event: Optional[dict[str, dict[str, Any]]]  # {"HardEmptyGrasp": {"at": [...], ...}}, {"Placed": {...}}, ...
    zone_added: Optional[bool]
    flushed: bool
    gate_on: bool
    zones: list[dict[str, Any]]  # {"center": [x, y, z], "radius": r}
    command: str  # "passthrough" | "filtered" | "push_back" | "stopped"
    correction: float
    subtask: int
    error: Optional[StepFault]

class Detection(TypedDict):
    position: list[float]
    confidence: float

class Track(TypedDict):
    id: int
    position: list[float]
    hits: int
    misses: int
    detection: Optional[int]
    seen: bool

@final
class Intervention:
    """The ProbeAct chain of one control step: probe -> tracker -> state machine -> escalation -> CBF filter.

    probe: a probe file (`probeact train-probe`), run without libtorch; None when every step passes its
    own `detections`. config: the intervention TOML the Rust loop reads (`probeact config --defaults`);
    config_toml: the same as text; neither: the defaults. subtasks: pick-and-place pairs in the episode.
    layout: where a hidden state's tokens sit (image and language poolings need it).

    Raises MissingFileError, ProbeFileError, ConfigError, InputError.
    """

    def __new__(
        cls,
        probe: Optional[_Path] = None,
        config: Optional[_Path] = None,
        *,
        config_toml: Optional[str] = None,
        subtasks: int = 1,
        layout: Optional[Layout] = None,
    ) -> "Intervention": ...
    def step(
        self,
        action: _Vec,
        ee: _Vec,
        gripper_width: float,
        *,
        hidden: Optional[npt.NDArray[np.float32]] = None,
        detections: Optional[_Rows] = None,
        place_target: Optional[_Vec] = None,
        true_target: Optional[_Vec] = None,
    ) -> Tuple[npt.NDArray[np.float64], StepRecord]:
        """One control step: (the 7-D action to execute, the step's record).

        action: the policy's proposed action (translation, rotation, gripper; +1 closes). ee: end effector.
        gripper_width: metres. hidden: this step's hidden state, float32 (tokens, dim), read by the probe; or
        detections: your own object positions (rows of 3); neither: no new frame (inside an action chunk).
        place_target, true_target: the subtask's placement target and true grasp target (the rho_clear
        flush), when known. Rotation and gripper are never changed; before any failure the action is
        returned unchanged, bit for bit.

        Raises InputError for a wrong length or shape, NaN or infinity, a negative width, both perceptions,
        or a hidden state the probe cannot read (TypeError for a value that is not numbers at all). The GIL
        is released while the chain runs.
        """
    def reset(self, subtasks: int = 1) -> None:
        """A new episode: tracker, state machine, escalation and subtask back to their initial state."""
    @property
    def subtask(self) -> int:
        """The current subtask index (Placed events so far)."""
    @property
    def fired(self) -> bool:
        """Whether a failure was recorded this episode."""
    @property
    def config(self) -> dict[str, Any]:
        """The configuration in force: {"intervention", "tracker", "fsm", "cbf"}."""
    @property
    def probe(self) -> Optional[dict[str, Any]]:
        """The probe file's header (config, widths, provenance), or None."""

@final
class Probe:
    """A trained probe file, run in plain Rust (float32, CPU; no libtorch)."""

    def __new__(cls, path: _Path) -> "Probe": ...
    def predict(
        self,
        hidden: npt.NDArray[np.float32],
        *,
        layout: Optional[Layout] = None,
        all_slots: bool = False,
    ) -> list[Detection]:
        """Detections of a hidden state (tokens, dim): those at or above the threshold, or every slot."""
    def predict_features(self, features: _Vec, *, all_slots: bool = False) -> list[Detection]:
        """Detections of an already pooled feature vector of feature_dim values."""
    @property
    def feature_dim(self) -> int: ...
    @property
    def layer(self) -> Optional[int]: ...
    @property
    def pooling(self) -> str:
        """`last`, `img-mean`, `lang-mean` or `img-spatial-GxG`."""
    @property
    def header(self) -> dict[str, Any]: ...

@final
class Tracker:
    """Online Hungarian identity tracking with a spatial gate (paper section 3.2).

    Keyword config: gate (m per frame, 0.12), max_misses (frames, 3), widen_gate_when_coasting (True),
    smoothing (0..1, 0). Unknown keys and out-of-range values raise InputError.
    """

    def __new__(
        cls,
        *,
        gate: float = ...,
        max_misses: int = ...,
        widen_gate_when_coasting: bool = ...,
        smoothing: float = ...,
    ) -> "Tracker": ...
    def update(self, detections: _Rows) -> list[Track]:
        """One frame of detections (any order) -> every live track, sorted by id."""
    @property
    def tracks(self) -> list[Track]: ...
    def clear_tracks(self) -> None: ...
    def reset(self) -> None: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class ClosedForm:
    """The closed-form CBF filter (Eq. 2), zones applied in sequence. gamma: the CBF rate (cbf.gamma)."""

    def __new__(cls, gamma: float = ...) -> "ClosedForm": ...
    def filter(self, x: _Vec, u: _Vec, zones: Sequence[_Zone]) -> npt.NDArray[np.float64]:
        """The translation closest to u with grad h(x)^T u >= -gamma h(x) for every zone; u itself when safe."""
    @property
    def gamma(self) -> float: ...

@final
class QpFilter:
    """The CBF filter as one QP over all zones (Clarabel). gamma: the CBF rate (cbf.gamma)."""

    def __new__(cls, gamma: float = ...) -> "QpFilter": ...
    def filter(self, x: _Vec, u: _Vec, zones: Sequence[_Zone]) -> npt.NDArray[np.float64]:
        """As ClosedForm.filter, all zones jointly."""
    @property
    def gamma(self) -> float: ...

def default_config() -> str:
    """The default intervention config as TOML, every key with its unit."""
