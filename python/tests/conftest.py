"""Shared helpers: the repository's paths, the Rust-recorded fixture, and probe files written from numpy."""

import json
import pathlib
import struct

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHIPPED_PROBE = ROOT / "eval" / "weights" / "probe_spatial.safetensors"
FIXTURE = pathlib.Path(__file__).parent / "data" / "loop_steps.jsonl"


def recorded_episodes():
    """The episodes `tests/fixture.rs` recorded from the Rust loop: header fields plus `steps`."""
    episodes = []
    with open(FIXTURE) as f:
        for line in f:
            o = json.loads(line)
            if "episode" in o:
                episodes.append(dict(o["episode"], steps=[]))
            else:
                episodes[-1]["steps"].append(o["step"])
    return episodes


def write_probe(path, weights, *, feature_dim, pca_dim, hidden, slots=4, pooling="last_token"):
    """Writes a probe file in the format `probeact train-probe` writes (safetensors, the `probeact_probe`
    header), from float arrays in `weights` (name -> array; PyTorch layouts: Linear weight is out x in)."""
    header = {
        "format": "probeact-probe",
        "version": 1,
        "config": {
            "layer": 3,
            "pooling": {"kind": pooling},
            "pca": {"n_components": pca_dim, "n_oversamples": 10, "n_iter": None, "seed": 0},
            "mlp": {"hidden": list(hidden), "slots": slots, "dropout": 0.1},
            "confidence_threshold": 0.5,
        },
        "feature_dim": feature_dim,
        "pca_dim": pca_dim,
        "meta": {"written_by": "python/tests/conftest.py"},
    }
    entries, blobs, offset = {}, [], 0
    for name in sorted(weights):
        a = np.ascontiguousarray(weights[name])
        dtype = {np.dtype(np.float32): "F32", np.dtype(np.float64): "F64"}[a.dtype]
        b = a.tobytes()
        entries[name] = {"dtype": dtype, "shape": list(a.shape), "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    entries["__metadata__"] = {"probeact_probe": json.dumps(header)}
    text = json.dumps(entries).encode()
    text += b" " * (-len(text) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)


def random_probe_weights(rng, *, feature_dim, pca_dim, hidden, slots=4):
    """Random weights of the probe's architecture (name -> array), scaled to keep activations O(1)."""
    w = {
        "pca.mean": rng.normal(size=feature_dim).astype(np.float32),
        "pca.components": (rng.normal(size=(pca_dim, feature_dim)) / np.sqrt(feature_dim)).astype(np.float32),
        "pca.explained_variance": np.linspace(2.0, 1.0, pca_dim),
        "scale.input": np.array([1.5]),
        "scale.target_mean": np.array([0.0, 0.1, 0.9]),
        "scale.target_std": np.array([0.2, 0.3, 0.05]),
    }
    width = pca_dim
    for i, h in enumerate(hidden):
        w[f"mlp.fc{i}.weight"] = (rng.normal(size=(h, width)) / np.sqrt(width)).astype(np.float32)
        w[f"mlp.fc{i}.bias"] = rng.normal(scale=0.1, size=h).astype(np.float32)
        w[f"mlp.ln{i}.weight"] = rng.uniform(0.5, 1.5, size=h).astype(np.float32)
        w[f"mlp.ln{i}.bias"] = rng.normal(scale=0.1, size=h).astype(np.float32)
        width = h
    w["mlp.head.weight"] = (rng.normal(size=(4 * slots, width)) / np.sqrt(width)).astype(np.float32)
    w["mlp.head.bias"] = rng.normal(scale=0.5, size=4 * slots).astype(np.float32)
    return w


def reference_forward(w, features, slots=4):
    """The probe's inference in float64 numpy, from its definition: PCA, scale, Linear -> LayerNorm -> ReLU
    layers, head, unscale, sigmoid. Returns (positions (slots, 3), confidences (slots,))."""
    x = (features.astype(np.float64) - w["pca.mean"]) @ w["pca.components"].T.astype(np.float64)
    x = x * w["scale.input"][0]
    i = 0
    while f"mlp.fc{i}.weight" in w:
        x = w[f"mlp.fc{i}.weight"].astype(np.float64) @ x + w[f"mlp.fc{i}.bias"]
        x = (x - x.mean()) / np.sqrt(x.var() + 1e-5) * w[f"mlp.ln{i}.weight"] + w[f"mlp.ln{i}.bias"]
        x = np.maximum(x, 0.0)
        i += 1
    out = w["mlp.head.weight"].astype(np.float64) @ x + w["mlp.head.bias"]
    pos = out[: 3 * slots].reshape(slots, 3) * w["scale.target_std"] + w["scale.target_mean"]
    conf = 1.0 / (1.0 + np.exp(-out[3 * slots :]))
    return pos, conf


@pytest.fixture(scope="session")
def episodes():
    return recorded_episodes()
