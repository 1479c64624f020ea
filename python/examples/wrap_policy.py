"""Wrap a policy's step in ProbeAct. Run from the repository root: python python/examples/wrap_policy.py"""
import numpy as np

import probeact

# The probe reads the policy's hidden state (the shipped one: layer 5, last token, 192 wide).
loop = probeact.Intervention("eval/weights/probe_spatial.safetensors", config=None, subtasks=1)
rng = np.random.default_rng(0)


def my_policy(obs):
    """Stand-in for your VLA: an action and that forward pass's hidden state, e.g. with PyTorch
    `out.hidden_states[5][0].float().cpu().numpy()` (tokens, dim)."""
    return np.r_[0.2 * rng.standard_normal(3), np.zeros(3), -1.0], rng.standard_normal((8, 192)).astype(np.float32)


def step(obs):
    action, hidden = my_policy(obs)
    executed, record = loop.step(action, obs["ee"], obs["gripper_width"], hidden=hidden)
    if record["event"] or record["command"] != "passthrough":
        print(f"{record['command']}: {record['event']}")
    return executed  # send this to the robot instead of `action`


for t in range(40):
    executed = step({"ee": [0.0, 0.0, 1.0 - 0.005 * t], "gripper_width": 0.08})
print("last action:", np.round(executed, 3), "| tracks:", len(loop.step(executed, [0, 0, 0.8], 0.08)[1]["tracks"]))
