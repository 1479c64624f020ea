#!/usr/bin/env python3
"""The figures of RUN.md from the three runs' records: per run, both arms' successes, the rescued and broken
episodes, the soft and hard empty-grasp reports of the ProbeAct arm (a soft report is false when the simulator
saw the object rise in the grasp attempt it falls in), and how much the chain changed.

    python3 results/stove-tuning-2026-12-21/soft_reports.py
"""
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def load(name):
    by = {}
    with open(os.path.join(HERE, name)) as f:
        for line in f:
            r = json.loads(line)
            if "arm" in r:
                by.setdefault(r["id"], {})[r["arm"]] = r
    return by


def attempt_of(record, step):
    for a in record["attempts"]:
        if a["step"] <= step <= a["end"]:
            return a
    return None


for name in ("default.jsonl", "frozen.jsonl", "unsettled.jsonl"):
    by = load(name)
    base = sum(d["baseline"]["success"] for d in by.values())
    pa = sum(d["probeact"]["success"] for d in by.values())
    rescued = sorted(i for i, d in by.items() if d["probeact"]["success"] and not d["baseline"]["success"])
    broken = sorted(i for i, d in by.items() if d["baseline"]["success"] and not d["probeact"]["success"])
    soft = false_soft = hard = 0
    for d in by.values():
        p = d["probeact"]
        for step, event in p["events"]:
            if "SoftEmptyGrasp" in event:
                soft += 1
                a = attempt_of(p, step)
                false_soft += bool(a and a["lifted"])
            hard += "HardEmptyGrasp" in event
    changed = sum(d["probeact"]["intervention"]["changed_steps"] > 0 for d in by.values())
    steps = sum(d["probeact"]["intervention"]["changed_steps"] for d in by.values())
    zones = sum(len(d["probeact"]["zones"]) for d in by.values())
    print(
        f"{name}: {len(by)} pairs; baseline {base}, ProbeAct {pa}; rescued {rescued}, broken {broken}; "
        f"soft reports {soft} ({false_soft} in attempts whose object rose), hard {hard}; "
        f"episodes changed {changed}, changed steps {steps}, zones {zones}"
    )
