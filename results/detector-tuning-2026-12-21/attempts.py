#!/usr/bin/env python3
"""The truly empty attempts that only a soft test could catch (the fingers never closed to eps_limit), from
the traces of `eval --trace`: where the hand was against the pick object, how far the object and the hand
rose, and the phases the state machine passed. Usage: attempts.py RESULTS.jsonl TRACE_DIR [EPS_LIMIT]"""
import json, sys

res, tdir = sys.argv[1], sys.argv[2]
eps = float(sys.argv[3]) if len(sys.argv) > 3 else 0.002
recs = [json.loads(l) for l in open(res)][1:]
n = 0
for r in recs:
    if r['arm'] != 'baseline' or r.get('error'):
        continue
    try:
        tr = [json.loads(l) for l in open(f"{tdir}/ep{r['id']:05d}-baseline.jsonl")]
    except FileNotFoundError:
        continue
    by = {s['step']: s for s in tr}
    for a in r['attempts']:
        if a['lifted'] or not a['ee_lifted']:
            continue
        st = [by[k] for k in range(a['step'], a['end']) if k in by]
        q_min = min(s['q'] for s in st)
        if q_min <= eps:
            continue
        n += 1
        pick = lambda s: s['truth'][0]
        dist = min(sum((s['ee'][i] - pick(s)[i]) ** 2 for i in range(3)) ** 0.5 for s in st)
        rise_obj = max(pick(s)[2] for s in st) - pick(st[0])[2]
        rise_ee = max(s['ee'][2] for s in st) - st[0]['ee'][2]
        phases = sorted(set(s['record']['phase'] for s in st))
        print(f"episode {r['id']:3d} {r['category']:12s} steps {a['step']}-{a['end']}: q_min {q_min*1000:.1f} mm, "
              f"nearest hand-object {dist*100:.1f} cm, object rose {rise_obj*100:.1f} cm, hand {rise_ee*100:.1f} cm, "
              f"phases {'/'.join(phases)}")
print(f"{n} truly empty attempts with the fingers above {eps*1000:.1f} mm throughout")
