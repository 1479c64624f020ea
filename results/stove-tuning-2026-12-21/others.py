#!/usr/bin/env python3
"""The other nine tasks (others-54.json): the frozen chain's run (both arms, `others-frozen.jsonl`) and chain
v2's ProbeAct arm (`others-v2.jsonl`), each ProbeAct arm paired by episode id with the frozen run's baseline
arm. The baseline arm does not depend on the chain config (the stove runs' three baselines agree record for
record on this machine), so one baseline serves both.

    python3 results/stove-tuning-2026-12-21/others.py
"""
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def records(name):
    with open(os.path.join(HERE, name)) as f:
        return [r for r in map(json.loads, f) if "arm" in r]


def attempt_of(record, step):
    for a in record["attempts"]:
        if a["step"] <= step <= a["end"]:
            return a
    return None


base = {r["id"]: r for r in records("others-frozen.jsonl") if r["arm"] == "baseline"}
for name in ("others-frozen.jsonl", "others-v2.jsonl"):
    pa = {r["id"]: r for r in records(name) if r["arm"] == "probeact"}
    ids = sorted(set(base) & set(pa))
    if len(ids) != len(pa) or len(ids) != len(base):
        sys.exit(f"{name}: {len(pa)} ProbeAct records, {len(base)} baseline, {len(ids)} paired: incomplete")
    rescued = [i for i in ids if pa[i]["success"] and not base[i]["success"]]
    broken = [i for i in ids if base[i]["success"] and not pa[i]["success"]]
    soft = false_soft = hard = 0
    for i in ids:
        for step, event in pa[i]["events"]:
            if "SoftEmptyGrasp" in event:
                soft += 1
                a = attempt_of(pa[i], step)
                false_soft += bool(a and a["lifted"])
            hard += "HardEmptyGrasp" in event
    changed = sum(pa[i]["intervention"]["changed_steps"] > 0 for i in ids)
    zones = sum(len(pa[i]["zones"]) for i in ids)
    print(
        f"{name}: {len(ids)} pairs; baseline {sum(base[i]['success'] for i in ids)}, ProbeAct "
        f"{sum(pa[i]['success'] for i in ids)}; rescued {rescued}, broken {broken}; soft reports {soft} "
        f"({false_soft} in attempts whose object rose), hard {hard}; episodes changed {changed}, zones {zones}"
    )
