"""Bad input raises a clear exception naming the argument (with the Rust error's message), never a panic
or a silent wrong answer."""

import numpy as np
import pytest

import probeact
from conftest import SHIPPED_PROBE

ACTION = [0.1, 0.0, -0.2, 0.0, 0.0, 0.0, -1.0]
EE = [0.0, 0.0, 1.0]


@pytest.fixture
def loop():
    return probeact.Intervention(SHIPPED_PROBE)


def test_wrong_lengths_and_shapes(loop):
    with pytest.raises(probeact.InputError, match=r"^action: expected 7 values, got 6$"):
        loop.step(ACTION[:6], EE, 0.08)
    with pytest.raises(probeact.InputError, match=r"^ee: expected 3 values, got 2$"):
        loop.step(ACTION, EE[:2], 0.08)
    with pytest.raises(probeact.InputError, match=r"detections\[1\]: expected 3 values, got 2"):
        loop.step(ACTION, EE, 0.08, detections=[[0.0, 0.0, 0.9], [0.1, 0.2]])
    with pytest.raises(probeact.InputError, match=r"hidden: expected a 2-D array \(tokens, dim\), got shape \[192\]"):
        loop.step(ACTION, EE, 0.08, hidden=np.zeros(192, dtype=np.float32))
    with pytest.raises(probeact.InputError, match=r"expected dtype float32, got float64"):
        loop.step(ACTION, EE, 0.08, hidden=np.zeros((1, 192)))
    with pytest.raises(probeact.InputError, match=r"give 100 features; the probe reads 192"):
        loop.step(ACTION, EE, 0.08, hidden=np.zeros((4, 100), dtype=np.float32))
    with pytest.raises(TypeError, match=r"action: expected a sequence of numbers, got str"):
        loop.step("go left", EE, 0.08)
    with pytest.raises(TypeError, match=r"hidden: expected a numpy float32 array"):
        loop.step(ACTION, EE, 0.08, hidden=[[0.0] * 192])


def test_nan_and_infinity(loop):
    bad = list(ACTION)
    bad[2] = float("nan")
    with pytest.raises(probeact.InputError, match=r"^action: value NaN at index 2 is not finite$"):
        loop.step(bad, EE, 0.08)
    with pytest.raises(probeact.InputError, match=r"ee: value inf at index 0"):
        loop.step(ACTION, [np.inf, 0.0, 1.0], 0.08)
    with pytest.raises(probeact.InputError, match=r"gripper_width: value NaN"):
        loop.step(ACTION, EE, float("nan"))
    with pytest.raises(probeact.InputError, match=r"gripper_width: -0.01 m is negative"):
        loop.step(ACTION, EE, -0.01)
    h = np.zeros((2, 192), dtype=np.float32)
    h[1, 5] = np.nan
    with pytest.raises(probeact.InputError, match=r"non-finite value in hidden state at index 197"):
        loop.step(ACTION, EE, 0.08, hidden=h)
    with pytest.raises(probeact.InputError, match=r"detections\[0\]: value NaN at index 1"):
        loop.step(ACTION, EE, 0.08, detections=np.array([[0.0, np.nan, 0.9]]))
    with pytest.raises(probeact.InputError, match=r"place_target: value NaN"):
        loop.step(ACTION, EE, 0.08, place_target=[np.nan, 0.0, 0.9])


def test_a_refused_step_changes_nothing(loop):
    """A step that raised never reached the chain: the next good step behaves as the first."""
    with pytest.raises(probeact.InputError):
        loop.step(ACTION, [np.nan, 0.0, 1.0], 0.08, detections=[[0.0, 0.0, 0.9]])
    fresh = probeact.Intervention(SHIPPED_PROBE)
    a1, r1 = loop.step(ACTION, EE, 0.08, detections=[[0.0, 0.0, 0.9]])
    a2, r2 = fresh.step(ACTION, EE, 0.08, detections=[[0.0, 0.0, 0.9]])
    assert a1.tolist() == a2.tolist() == ACTION
    assert [t["position"] for t in r1["tracks"]] == [t["position"] for t in r2["tracks"]]


def test_arguments_that_do_not_go_together(loop):
    with pytest.raises(probeact.InputError, match="not both"):
        loop.step(ACTION, EE, 0.08, hidden=np.zeros((1, 192), dtype=np.float32), detections=[])
    no_probe = probeact.Intervention()
    with pytest.raises(probeact.InputError, match="has no probe"):
        no_probe.step(ACTION, EE, 0.08, hidden=np.zeros((1, 192), dtype=np.float32))
    with pytest.raises(probeact.InputError, match="not both"):
        probeact.Intervention(config="a.toml", config_toml="")


def test_missing_and_malformed_files(tmp_path):
    missing = tmp_path / "nope.safetensors"
    with pytest.raises(probeact.MissingFileError, match=r"I/O error on .*nope\.safetensors") as e:
        probeact.Intervention(missing)
    assert isinstance(e.value, FileNotFoundError) and isinstance(e.value, probeact.ProbeActError)
    with pytest.raises(probeact.MissingFileError, match=r"nope\.toml"):
        probeact.Intervention(config=tmp_path / "nope.toml")
    with pytest.raises(FileNotFoundError):
        probeact.Probe(str(missing))
    half = tmp_path / "half.safetensors"
    half.write_bytes(SHIPPED_PROBE.read_bytes()[:5000])
    with pytest.raises(probeact.ProbeFileError, match=r"malformed file .*half\.safetensors"):
        probeact.Probe(half)
    text = tmp_path / "text.safetensors"
    text.write_text("not a probe")
    with pytest.raises(probeact.ProbeFileError, match="not a safetensors file"):
        probeact.Intervention(text)


def test_bad_configs_name_the_file_and_key(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[cbf]\nr_sfae = 0.1\n")
    with pytest.raises(probeact.ConfigError, match=r"(?s)bad\.toml.*unknown field `r_sfae`"):
        probeact.Intervention(config=cfg)
    with pytest.raises(probeact.ConfigError, match=r"(?s)config_toml.*cbf"):
        probeact.Intervention(config_toml="[cbf]\nr_safe = -1.0\n")
    with pytest.raises(probeact.ConfigError):
        probeact.Intervention(config_toml="[intervention]\nfilter = \"lp\"\n")


def test_components_refuse_bad_input():
    f = probeact.ClosedForm()
    with pytest.raises(probeact.InputError, match=r"zones\[0\]"):
        f.filter([0, 0, 1], [0.1, 0, 0], [([0.0, 0.0, 1.0], -0.05)])
    with pytest.raises(probeact.InputError, match="zones"):
        f.filter([0, 0, 1], [0.1, 0, 0], [{"centre": [0, 0, 1], "radius": 0.05}])
    with pytest.raises(probeact.InputError, match=r"^u: expected 3 values, got 7$"):
        probeact.QpFilter().filter([0, 0, 1], ACTION, [])
    with pytest.raises(probeact.InputError):
        probeact.ClosedForm(gamma=-1.0)
    with pytest.raises(probeact.InputError, match="unknown field `gait`"):
        probeact.Tracker(gait=0.1)
    with pytest.raises(probeact.InputError):
        probeact.Tracker(gate=-0.1)
    with pytest.raises(probeact.InputError, match=r"detections\[0\]: value NaN"):
        probeact.Tracker().update([[np.nan, 0, 0]])
    p = probeact.Probe(SHIPPED_PROBE)
    with pytest.raises(probeact.InputError, match="expected 192, got 3"):
        p.predict_features([0.0, 0.0, 0.0])
