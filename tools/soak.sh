#!/usr/bin/env bash
# Soak run: EPISODES episodes (x both arms) in ONE long-lived `probeact eval` process with 2 workers, sampling
# its memory (VmRSS, VmHWM, VmSize from /proc/PID/status), open file handles (/proc/PID/fd) and threads every
# SOAK_INTERVAL seconds into soak.csv, then fitting RSS against episodes after warm-up.
#
#   tools/soak.sh EPISODES [OUT_DIR]        # run + fit (OUT_DIR default results/soak-<date>)
#   tools/soak.sh fit OUT_DIR/soak.csv      # the fit alone
#
# The cheapest real configuration: the scripted expert (no network) with a phantom grasp (so ProbeAct's chain
# intervenes), simulator-oracle perception, a libero_spatial manifest of every perturbation category, both arms.
# The bulky JSONL results go to SOAK_WORK (default target/soak, ignored); OUT_DIR gets only soak.csv and
# soak.log. The run is niced (the machine is shared); start it with nohup for a long one.
# Environment: PROBEACT_BIN (default: build target/h-soak/release/probeact), SOAK_INTERVAL (10 s),
# SOAK_JOBS (2), SOAK_WARMUP (episodes excluded from the fit, default 10 % of EPISODES, at least 20).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)

fit() { # CSV [WARMUP_EPISODES]
  python3 - "$1" "${2:-}" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
if len(rows) < 3:
    sys.exit(f"{sys.argv[1]}: only {len(rows)} samples")
arms = 2
ep = [int(r["records"]) / arms for r in rows]
n = ep[-1]
warm = float(sys.argv[2]) if sys.argv[2] else min(max(20.0, 0.1 * n), 0.5 * n)
mb = lambda kb: int(kb) / 1024
pts = [(e, int(r["vmrss_kb"]) * 1024) for e, r in zip(ep, rows) if e >= warm]
def lin(p):
    k = len(p); mx = sum(x for x, _ in p) / k; my = sum(y for _, y in p) / k
    sxx = sum((x - mx) ** 2 for x, _ in p)
    b = sum((x - mx) * (y - my) for x, y in p) / sxx
    res = [y - (my + b * (x - mx)) for x, y in p]
    se = (sum(r * r for r in res) / (k - 2) / sxx) ** 0.5 if k > 2 else float("nan")
    return b, my - b * mx, se
first = next(r for e, r in zip(ep, rows) if e >= warm)
print(f"samples {len(rows)}, wall {float(rows[-1]['t_s']):.0f} s, episodes {n:.0f} ({rows[-1]['records']} records)")
print(f"RSS MiB: start {mb(rows[0]['vmrss_kb']):.0f}, after warm-up ({warm:.0f} episodes) {mb(first['vmrss_kb']):.0f}, "
      f"end {mb(rows[-1]['vmrss_kb']):.0f}, max sampled {max(mb(r['vmrss_kb']) for r in rows):.0f}, "
      f"VmHWM at end {mb(rows[-1]['vmhwm_kb']):.0f}")
for k in ("fds", "threads"):
    v = [int(r[k]) for r in rows]
    w = [int(r[k]) for e, r in zip(ep, rows) if e >= warm]
    print(f"{k}: start {v[0]}, min/max after warm-up {min(w)}/{max(w)}, end {v[-1]}")
# Each episode builds and frees a whole simulator, so a single sample lands anywhere between the floor and a
# peak: the floor (min) of each tenth of the run is the steadier view of retained memory.
tenth = [[] for _ in range(10)]
for e, r in zip(ep, rows):
    tenth[min(9, int(10 * e / n)) if n else 0].append(mb(r["vmrss_kb"]))
print("RSS MiB by tenth of the run (min/median/max): " + ", ".join(
    f"{min(t):.0f}/{sorted(t)[len(t) // 2]:.0f}/{max(t):.0f}" for t in tenth if t))
if len(pts) >= 3 and pts[-1][0] > pts[0][0]:
    b, a, se = lin(pts)
    print(f"fit RSS = a + b*episodes over {len(pts)} samples (episodes {pts[0][0]:.0f}..{pts[-1][0]:.0f}): "
          f"b = {b:.0f} +/- {se:.0f} bytes/episode (a = {a / 2**20:.0f} MiB); "
          f"extrapolated over 10000 episodes: {b * 1e4 / 2**20:.1f} MiB")
PY
}

if [[ "${1:-}" == fit ]]; then
  fit "${2:?soak.csv}" "${3:-}"
  exit 0
fi

EPISODES=${1:?usage: tools/soak.sh EPISODES [OUT_DIR]}
OUT=${2:-$ROOT/results/soak-$(date +%F)}
WORK=${SOAK_WORK:-$ROOT/target/soak}
INTERVAL=${SOAK_INTERVAL:-10}
JOBS=${SOAK_JOBS:-2}
mkdir -p "$OUT" "$WORK"
OUT=$(cd "$OUT" && pwd)
BIN=${PROBEACT_BIN:-}
if [[ -z "$BIN" ]]; then
  (cd "$ROOT" && CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target/h-soak} \
    cargo build --release -p probeact-eval --bin probeact)
  BIN=${CARGO_TARGET_DIR:-$ROOT/target/h-soak}/release/probeact
fi
export PROBEACT_DEPS=${PROBEACT_DEPS:-$ROOT/.deps}

# libero_spatial has 10 tasks x 7 perturbed categories: enough per category to cover EPISODES.
PER=$(((EPISODES + 69) / 70))
rm -f "$WORK/manifest.json" "$WORK/results.jsonl"
"$BIN" manifest --suites libero_spatial --per-category "$PER" --out "$WORK/manifest.json" >/dev/null
CMD=(nice -n 10 "$BIN" eval --manifest "$WORK/manifest.json" --policy expert --oracle
  --expert-grasp-offset 0.06,0,0 --arms baseline,probeact --jobs "$JOBS" --limit "$EPISODES" --quiet
  --out "$WORK/results.jsonl")
{
  echo "date: $(date -Is)"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
  echo "binary: $BIN"
  echo "command: ${CMD[*]}"
} >"$OUT/soak.log"

# nohup and nice exec, so $! is the probeact process itself.
nohup "${CMD[@]}" >>"$OUT/soak.log" 2>&1 &
PID=$!
CSV=$OUT/soak.csv
echo "t_s,records,vmrss_kb,vmhwm_kb,vmsize_kb,fds,threads" >"$CSV"
T0=$(date +%s.%N)
sleep 1 # past nohup/nice's exec, so the first sample is probeact's own
field() { sed -n "s/^$1:[[:space:]]*\([0-9]*\) kB/\1/p" "/proc/$PID/status" 2>/dev/null; }
while kill -0 "$PID" 2>/dev/null; do
  rss=$(field VmRSS) hwm=$(field VmHWM) vsz=$(field VmSize)
  thr=$(sed -n 's/^Threads:[[:space:]]*//p' "/proc/$PID/status" 2>/dev/null || true)
  fds=$(ls "/proc/$PID/fd" 2>/dev/null | wc -l)
  recs=$( (wc -l <"$WORK/results.jsonl") 2>/dev/null || echo 0)
  # A sample taken while the process is exiting is incomplete: keep only whole ones.
  if [[ -n "$rss" && -n "$hwm" && -n "$thr" ]]; then
    printf '%.1f,%s,%s,%s,%s,%s,%s\n' "$(echo "$(date +%s.%N) - $T0" | bc)" "$recs" "$rss" "$hwm" "$vsz" \
      "$fds" "$thr" >>"$CSV"
  fi
  sleep "$INTERVAL"
done
wait "$PID" && RC=0 || RC=$?
WALL=$(echo "$(date +%s.%N) - $T0" | bc)
{
  echo "exit: $RC after $WALL s; records: $(wc -l <"$WORK/results.jsonl")"
  fit "$CSV"
} | tee -a "$OUT/soak.log"
exit "$RC"
