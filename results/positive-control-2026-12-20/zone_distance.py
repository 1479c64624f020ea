#!/usr/bin/env python3
"""Rescue rate by where the first zone sits, from a run's committed records (stdlib only).

For every pair whose baseline arm failed and whose ProbeAct arm made a zone: the horizontal distance from the
first zone's centre to the pick target's position as the chain last reported it (`target_at` of the ProbeAct
arm's last failure event; under `--oracle` that is the simulator's true position). Prints the rescue rate per
distance bin, and the pairs that failed with a zone, with their distances.

    python3 zone_distance.py c-closing-entry/results.jsonl
"""
import json
import math
import sys


def main(path):
    with open(path) as f:
        lines = f.read().splitlines()
    pairs = {}
    for n, line in enumerate(lines[1:], start=2):
        try:
            r = json.loads(line)
        except json.JSONDecodeError as e:
            sys.exit(f"{path}:{n}: not a JSON record: {e}")
        pairs.setdefault(r["id"], {})[r["arm"]] = r
    bins = [(0.0, 0.06), (0.06, 0.08), (0.08, math.inf)]
    counts = {b: [0, 0] for b in bins}
    no_zone = [0, 0]
    failed = []
    for i, arms in sorted(pairs.items()):
        base, pa = arms.get("baseline"), arms.get("probeact")
        if base is None or pa is None or base["success"]:
            continue
        zones = pa.get("zones") or []
        target = None
        for _, event in pa.get("events") or []:
            for v in event.values():
                if isinstance(v, dict) and v.get("target_at") is not None:
                    target = v["target_at"]
        if not zones or target is None:
            no_zone[0] += pa["success"]
            no_zone[1] += 1
            continue
        c = zones[0][0]
        d = math.hypot(c[0] - target[0], c[1] - target[1])
        for lo, hi in bins:
            if lo <= d < hi:
                counts[(lo, hi)][0] += pa["success"]
                counts[(lo, hi)][1] += 1
        if not pa["success"]:
            failed.append((i, d))
    print("first zone's centre to the target, horizontal | rescued / baseline failures")
    for (lo, hi), (k, n) in counts.items():
        name = f"< {hi * 100:.0f} cm" if lo == 0 else (f">= {lo * 100:.0f} cm" if hi == math.inf else f"{lo * 100:.0f}-{hi * 100:.0f} cm")
        print(f"{name} | {k}/{n}")
    print(f"no zone | {no_zone[0]}/{no_zone[1]}")
    print("failed with a zone (id, cm):", ", ".join(f"{i} {d * 100:.1f}" for i, d in failed))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
