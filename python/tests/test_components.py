"""The probe, the tracker and the filters on their own."""

import numpy as np
import pytest

import probeact
from conftest import SHIPPED_PROBE, random_probe_weights, reference_forward, write_probe


def test_the_probe_computes_its_definition(tmp_path):
    """A probe file written from numpy, read by the Rust probe: slots equal a float64 numpy forward pass
    to float32 rounding."""
    rng = np.random.default_rng(11)
    dims = dict(feature_dim=48, pca_dim=16, hidden=[32, 24])
    w = random_probe_weights(rng, **dims)
    path = tmp_path / "p.safetensors"
    write_probe(path, w, **dims)
    p = probeact.Probe(path)
    assert (p.feature_dim, p.layer, p.pooling) == (48, 3, "last")
    for _ in range(20):
        h = rng.normal(size=(3, 48)).astype(np.float32)
        pos, conf = reference_forward(w, h[-1])
        slots = p.predict(h, all_slots=True)
        assert np.allclose([s["position"] for s in slots], pos, atol=1e-5)
        assert np.allclose([s["confidence"] for s in slots], conf, atol=1e-5)
        above = p.predict(h)
        assert len(above) == int((conf >= 0.5).sum())
        assert p.predict_features(h[-1], all_slots=True) == slots


def test_image_poolings_need_a_layout(tmp_path):
    rng = np.random.default_rng(3)
    dims = dict(feature_dim=8, pca_dim=4, hidden=[8])
    path = tmp_path / "img.safetensors"
    write_probe(path, random_probe_weights(rng, **dims), **dims, pooling="img_mean")
    h = rng.normal(size=(10, 8)).astype(np.float32)
    with pytest.raises(probeact.InputError, match="needs `layout`"):
        probeact.Intervention(path).step([0.0] * 7, [0, 0, 1], 0.08, hidden=h)
    loop = probeact.Intervention(path, layout={"images": [(1, 3, 3)]})
    _, record = loop.step([0.0] * 7, [0, 0, 1], 0.08, hidden=h)
    p = probeact.Probe(path)
    assert [d["position"] for d in p.predict(h, layout={"images": [(1, 3, 3)]})] == record["detections"]
    with pytest.raises(probeact.InputError, match="layout"):
        probeact.Intervention(path, layout={"images": "front"})


def test_the_tracker_keeps_identities():
    t = probeact.Tracker(gate=0.1)
    first = t.update([[0.0, 0.0, 0.9], [0.3, 0.0, 0.9]])
    assert [x["id"] for x in first] == [0, 1]
    second = t.update(np.array([[0.31, 0.0, 0.9], [0.01, 0.0, 0.9]]))
    assert {x["id"]: x["detection"] for x in second} == {0: 1, 1: 0}
    assert all(x["seen"] for x in second) and t.config["gate"] == 0.1
    t.update([])
    assert [x["misses"] for x in t.tracks] == [1, 1]
    t.reset()
    assert t.tracks == []


def test_the_filters_leave_safe_actions_alone_and_keep_out_of_zones():
    zone = ([0.0, 0.0, 1.0], 0.05)
    x, away, toward = [0.1, 0.0, 1.0], [0.5, 0.0, 0.0], [-1.0, 0.0, 0.0]
    for f in (probeact.ClosedForm(), probeact.QpFilter()):
        assert f.filter(x, away, [zone]).tolist() == away
        assert f.filter(x, toward, []).tolist() == toward
        u = f.filter(x, toward, [zone])
        # Eq. 2: ∇h(x)ᵀu ≥ −γ h(x), h = ‖x − c‖² − r², ∇h = 2(x − c); the minimal change lies on the boundary.
        h = 0.1**2 - 0.05**2
        assert 2 * 0.1 * u[0] >= -f.gamma * h - 1e-9
        assert u[0] == pytest.approx(-f.gamma * h / 0.2)
        assert u[1:].tolist() == [0.0, 0.0]
    qp, cf = probeact.QpFilter(), probeact.ClosedForm()
    assert np.allclose(qp.filter(x, toward, [zone]), cf.filter(x, toward, [zone]), atol=1e-6)


def test_default_config_round_trips():
    text = probeact.default_config()
    assert "[cbf]" in text and "# m" in text
    loop = probeact.Intervention(config_toml=text)
    assert loop.config == probeact.Intervention().config
    assert loop.config["tracker"]["gate"] == 0.25
    assert probeact.Intervention(SHIPPED_PROBE).probe["config"]["layer"] == 5
    assert probeact.__version__ == "0.1.0"


def test_the_example_runs():
    import subprocess
    import sys

    from conftest import ROOT

    out = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "wrap_policy.py")],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "last action:" in out.stdout and "tracks:" in out.stdout
