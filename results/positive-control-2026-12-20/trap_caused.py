#!/usr/bin/env python3
"""Which of a positive-control run's baseline failures the memory trap caused: those the untrapped expert
(the same scripted expert on the same episodes, no fault: `untrapped/results.jsonl`) solves. Prints the
rescue rate over all baseline failures and over the trap-caused ones, with Wilson 95 % intervals, and lists
the unrescued trap-caused episodes.

Usage: trap_caused.py RUN/results.jsonl untrapped/results.jsonl"""
import json
import math
import sys


def load(path):
    recs = {}
    for line in open(path):
        r = json.loads(line)
        if "arm" in r:
            recs[(r["id"], r["arm"])] = r
    return recs


def wilson(k, n, z=1.959964):
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (100 * (c - h), 100 * (c + h))


run, untrapped = load(sys.argv[1]), load(sys.argv[2])
ids = sorted({i for i, a in run if a == "baseline" and (i, "probeact") in run})
missing = [i for i in ids if (i, "baseline") not in untrapped]
if missing:
    sys.exit(f"the untrapped run lacks episodes {missing}")
solved = sum(untrapped[(i, "baseline")]["success"] for i in ids)
print(f"untrapped expert: {solved}/{len(ids)} of the run's episodes")
fails = [i for i in ids if not run[(i, "baseline")]["success"]]
caused = [i for i in fails if untrapped[(i, "baseline")]["success"]]
own = [i for i in fails if not untrapped[(i, "baseline")]["success"]]
rescued = lambda ep: [i for i in ep if run[(i, "probeact")]["success"]]
for name, group in (("all baseline failures", fails), ("trap-caused (the untrapped expert solves them)", caused),
                    ("the expert's own (the untrapped expert fails them too)", own)):
    k, n = len(rescued(group)), len(group)
    lo, hi = wilson(k, n)
    pct = 100 * k / n if n else float("nan")
    print(f"{name}: rescued {k}/{n} ({pct:.1f} % [{lo:.1f}, {hi:.1f}])")
succ = [i for i in ids if run[(i, "baseline")]["success"]]
broken = [i for i in succ if not run[(i, "probeact")]["success"]]
print(f"broken: {len(broken)}/{len(succ)} {broken}")
print(f"the expert's own failures: {own}")
print(f"trap-caused, not rescued: {[i for i in caused if not run[(i, 'probeact')]['success']]}")
