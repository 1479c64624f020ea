#!/usr/bin/env python3
"""The grasp attempts that closed and reopened without a lift, from the traces of a passive-chain run
(`eval --trace`): how far the fingers closed, how long, and where the hand was against the pick object (the
simulator's truth), split by whether the episode succeeded. Usage: closes.py RESULTS.jsonl TRACE_DIR [EPS_LIMIT]

An attempt is the record's `attempts` entry (from the fingers beginning to close to their reopening or the
episode's end); `ee_lifted` false means the hand never rose 3 cm in it. At the frame of its narrowest width:
`dh` the horizontal hand-to-pick-object distance, `dz` the hand's height above the object's origin."""
import collections, json, sys

res, tdir = sys.argv[1], sys.argv[2]
eps = float(sys.argv[3]) if len(sys.argv) > 3 else 0.002
recs = [json.loads(l) for l in open(res)][1:]
recs = [r for r in recs if r['arm'] == 'baseline' and not r.get('error')]
rows = []
for r in recs:
    try:
        tr = [json.loads(l) for l in open(f"{tdir}/ep{r['id']:05d}-baseline.jsonl")]
    except FileNotFoundError:
        continue
    by = {s['step']: s for s in tr}
    for a in r['attempts']:
        if a['ee_lifted']:
            continue
        st = [by[k] for k in range(a['step'], a['end']) if k in by]
        if not st:
            continue
        s = min(st, key=lambda s: s['q'])
        p, e = s['truth'][0], s['ee']
        rows.append(dict(ep=r['id'], succ=r['success'], q=s['q'], len=a['end'] - a['step'],
                         dh=((e[0] - p[0]) ** 2 + (e[1] - p[1]) ** 2) ** 0.5, dz=e[2] - p[2],
                         phase=s['record']['phase'], at=e))
ns = sum(r['success'] for r in recs)
nf = len(recs) - ns
def split(g):
    s = sum(x['succ'] for x in g)
    return f"{len(g)} | {s} ({s / ns:.2f}) | {len(g) - s} ({(len(g) - s) / nf:.2f})"
full = [x for x in rows if x['q'] <= eps]
part = [x for x in rows if x['q'] > eps]
print(f"{len(recs)} episodes ({ns} successes, {nf} failures); {sum(len(r['attempts']) for r in recs)} attempts\n")
print("| attempts without a lift | all | in successes (per episode) | in failures (per episode) |")
print("|---|---|---|---|")
for name, g in [("all", rows),
                (f"fingers closed to ≤ {eps * 1000:.0f} mm (nothing between them)", full),
                ("  of which within 5 cm of the pick object (horizontal)", [x for x in full if x['dh'] < 0.05]),
                ("  of which in the state machine's Grasping phase", [x for x in full if x['phase'] == 'Grasping']),
                (f"fingers stopped above {eps * 1000:.0f} mm", part),
                ("  of which within 5 cm of the pick object", [x for x in part if x['dh'] < 0.05]),
                ("  of which ≤ 8 frames long (one chunk)", [x for x in part if x['len'] <= 8]),
                ("  of which never narrower than 20 mm", [x for x in part if x['q'] >= 0.02])]:
    print(f"| {name} | {split(g)} |")
# Repeats: full closes of one episode within 5 cm of an earlier full close of the same episode.
rep = 0
byep = collections.defaultdict(list)
for x in full:
    byep[x['ep']].append(x['at'])
for ats in byep.values():
    for i, a in enumerate(ats):
        if any(sum((a[k] - b[k]) ** 2 for k in range(3)) ** 0.5 < 0.05 for b in ats[:i]):
            rep += 1
print(f"\nfull closes within 5 cm of an earlier full close of the same episode: {rep} of {len(full)}, "
      f"in {sum(1 for v in byep.values() if len(v) > 1)} of the {len(byep)} episodes with any")
print("horizontal distance of the full closes to the pick object, cm:",
      dict(sorted(collections.Counter(min(int(x['dh'] * 10) * 10, 50) for x in full).items())))
