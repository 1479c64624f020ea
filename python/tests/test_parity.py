"""The Python loop against the Rust loop on the steps `tests/fixture.rs` recorded from it: the same
executed actions and the same records (events, commands, zones, tracks), bit for bit."""

import numpy as np
import pytest

import probeact
from conftest import ROOT, recorded_episodes


@pytest.mark.parametrize("episode", recorded_episodes(), ids=lambda e: e["name"])
def test_python_loop_gives_the_rust_loops_actions_and_records(episode):
    probe = ROOT / episode["probe"] if episode["probe"] else None
    loop = probeact.Intervention(probe, config_toml=episode["config_toml"], subtasks=episode["subtasks"])
    events_py, events_rust = [], []
    for k, s in enumerate(episode["steps"]):
        i = s["input"]
        kw = {}
        if "hidden" in i:
            h = i["hidden"]
            kw["hidden"] = np.asarray(h["data"], dtype=np.float32).reshape(h["tokens"], h["dim"])
        if "detections" in i:
            # Lists on even steps, numpy arrays on odd ones: both are accepted.
            kw["detections"] = i["detections"] if k % 2 == 0 else np.asarray(i["detections"], dtype=float).reshape(-1, 3)
        action = np.asarray(i["action"]) if k % 2 else i["action"]
        executed, record = loop.step(
            action, i["ee"], i["gripper_width"],
            place_target=i["place_target"], true_target=i["true_target"], **kw,
        )
        assert executed.dtype == np.float64 and executed.shape == (7,)
        assert executed.tolist() == s["action"], f"step {s['t']}"
        assert record == s["record"], f"step {s['t']}"
        events_py.append(record["event"])
        events_rust.append(s["record"]["event"])
    assert events_py == events_rust
    assert any(e is not None for e in events_py)


def test_the_episodes_exercise_the_whole_chain(episodes):
    records = [s["record"] for e in episodes for s in e["steps"]]
    commands = {r["command"] for r in records}
    assert {"passthrough", "filtered", "push_back"} <= commands
    assert any(r["zone_added"] is True for r in records)
    assert any(r["event"] and "Placed" in r["event"] for r in records)
    assert any("hidden" in s["input"] for e in episodes for s in e["steps"])


def test_reset_starts_a_new_episode_with_the_same_outcome(episodes):
    e = episodes[0]
    loop = probeact.Intervention(config_toml=e["config_toml"], subtasks=e["subtasks"])

    def run():
        out = []
        for s in e["steps"]:
            i = s["input"]
            a, r = loop.step(i["action"], i["ee"], i["gripper_width"], detections=i.get("detections"),
                             place_target=i["place_target"], true_target=i["true_target"])
            # Track ids are never reused, not even after reset: compare what the ids do not decide.
            out.append((a.tolist(), r["event"] and list(r["event"]), r["command"], r["zone_added"]))
        return out

    first = run()
    assert loop.fired and loop.subtask == 1
    loop.reset(e["subtasks"])
    assert not loop.fired and loop.subtask == 0
    assert run() == first
