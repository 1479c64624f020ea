#!/bin/bash
# Device run, in two stages; everything under $OUT comes back (at most 8 files).
#   STAGE=train: collect demonstrations (one process per task), merge, train BcPolicy on CUDA, bc-eval.
#   STAGE=bench: probe data (one process per shard) from the weights in .bcdev/bc.safetensors, the Table 5
#                sweep, then the default benchmark (one process per shard) with the best probe, merged, reported.
# One process per simulator, never threads: NVIDIA's EGL display is one per process, and a renderer dropped
# in one thread (glutin terminates the display on drop) breaks the contexts of the others (seen as
# `OpenGL error 0x502 in mjr_makeContext` with collect-demos --jobs 15).
#   STAGE=resume: continue the training of an earlier STAGE=train call on the same warm machine (its demonstrations
#                and checkpoint are still in /tmp) to STEPS, then bc-eval.
# Training runs either for TRAIN_S seconds (--time-budget-s) or, with STEPS set, for STEPS optimiser steps,
# stopping at STOP_AT (with a checkpoint and the weights so far) when the run is split over two calls.
# Knobs (environment): SUITE, DEMOS (per task), COLLECT_S, TRAIN_S, STEPS, STOP_AT, EVAL_S, EVAL_INITS, EVAL_SPLIT,
#   BATCH, LR, TRAIN_CFG,
#   P (processes), PROBE_S, PROBE_INITS, PROBE_CATEGORIES, PROBE_STEPS, SWEEP_S, PROBE_EPOCHS, PROBE_PCA, PROBE_HIDDEN, PROBE_TEST, BENCH_S.
# Run from the repo root on the device machine with carry [".bcdev", ".gl"]; see tools/bc_gpu/README.md.
set -u
T0=$(date +%s)
el() { echo "[$(( $(date +%s) - T0 )) s] $*"; }
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT"
exec > >(tee "$OUT/log.txt") 2>&1
for f in .gl/*.deb; do dpkg -x "$f" / 2>/dev/null; done; ldconfig 2>/dev/null
# xz through Python's lzma: the machine's image may lack the xz tool.
unxz() { python3 -c "import lzma,shutil,sys; shutil.copyfileobj(lzma.open(sys.argv[1]), open(sys.argv[2], 'wb'))" "$1" "$2"; }
mkdir -p /tmp/deps /tmp/bin
unxz .bcdev/deps.tar.xz /tmp/deps.tar && tar xf /tmp/deps.tar -C /tmp/deps && rm /tmp/deps.tar
unxz .bcdev/probeact.xz /tmp/bin/probeact && chmod +x /tmp/bin/probeact
unxz .bcdev/libmujoco.so.xz /tmp/bin/libmujoco.so.3.17.0
TORCH=$(python3 -c "import torch,os;print(os.path.dirname(torch.__file__))")
export LD_LIBRARY_PATH=$TORCH/lib:/tmp/bin:${LD_LIBRARY_PATH:-}
export LD_PRELOAD=$TORCH/lib/libtorch_cuda.so
export PROBEACT_DEPS=/tmp/deps MUJOCO_GL=egl OMP_NUM_THREADS=1
V=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
[ -f $V ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$V
B=/tmp/bin/probeact
S=${SUITE:-libero_spatial}
P=${P:-15}
nvidia-smi -L; OMP_NUM_THREADS= nproc; free -g | head -2
el "setup done ($("$B" --version))"
# Runs "$@" once per shard i/P in the background with {} replaced by i, logs to /tmp/log-<name>-i; waits.
shards() {
  local name=$1 limit=$2; shift 2
  local pids=()
  for i in $(seq 0 $((P - 1))); do
    timeout "$limit" "${@//\{\}/$i}" > "/tmp/log-$name-$i" 2>&1 &
    pids+=($!)
  done
  wait "${pids[@]}"
  tail -n 2 /tmp/log-$name-* | grep -v '^$' | head -n 40
}

# Waits name their PIDs: a bare `wait` also waits for the `tee` of the log's process substitution (bash >= 5.1),
# which never exits (the first device run hung there for its whole 600 s).
# Held-out init states (bc-eval's default split): one process per task and part of EVAL_INITS (EVAL_SPLIT parts).
bc_eval() {
  local epids=() a b n=${EVAL_SPLIT:-1} lo hi
  [[ ${EVAL_INITS:-0..6} =~ ^[0-9]+\.\.[0-9]+$ ]] || { el "EVAL_INITS must be a..b (end excluded), not ${EVAL_INITS}"; exit 1; }
  IFS=. read -r a _ b <<< "${EVAL_INITS:-0..6}"
  for t in $(seq 0 9); do
    for k in $(seq 0 $((n - 1))); do
      lo=$((a + (b - a) * k / n)) hi=$((a + (b - a) * (k + 1) / n))
      [ "$lo" -lt "$hi" ] || continue
      timeout "${EVAL_S:-100}" "$B" bc-eval --weights "$OUT/bc.safetensors" --suite "$S" --tasks "$t" \
        --inits "$lo..$hi" --out "/tmp/eval-$t-$k.jsonl" --quiet > "/tmp/log-eval-$t-$k" 2>&1 &
      epids+=($!)
    done
  done
  wait "${epids[@]}"
  cat /tmp/eval-*.jsonl > "$OUT/eval.jsonl"
  el "bc-eval: $(grep -c '"success":true' "$OUT/eval.jsonl") / $(wc -l < "$OUT/eval.jsonl") successes"
}
train() {
  local len
  if [ -n "${STEPS:-}" ]; then
    len="--steps $STEPS ${STOP_AT:+--stop-at $STOP_AT} $*"
  else
    len="--time-budget-s ${TRAIN_S:-230}"
  fi
  # shellcheck disable=SC2086
  "$B" train-policy --data /tmp/demos/all --out "$OUT/bc.safetensors" --checkpoint /tmp/bc.ckpt --device cuda \
    --f16 $len --batch-size "${BATCH:-256}" --lr "${LR:-5e-4}" --log-every 250 \
    --checkpoint-every 0 ${TRAIN_CFG:+--train-config $TRAIN_CFG}
  el "train rc=$?"
  [ -f "$OUT/bc.safetensors" ] || exit 1
}
if [ "${STAGE:-train}" = train ]; then
  # One process per task; the tasks in SPLIT (the slowest to collect: on 2026-12-14 tasks 4, 6, 8 and 9 did
  # not reach 50 in 190 s) get two, each collecting half of the slots.
  pids=() d=${DEMOS:-50}
  for t in $(seq 0 9); do
    if [[ " ${SPLIT-4 6 8 9} " == *" $t "* ]]; then parts="0..$((d / 2)) $((d / 2))..$d"; else parts="0..$d"; fi
    for r in $parts; do
      timeout "${COLLECT_S:-190}" "$B" collect-demos --suite "$S" --tasks "$t" --slots "$r" \
        --out "/tmp/demos/t$t-${r%%.*}" --quiet > "/tmp/log-collect-$t-${r%%.*}" 2>&1 &
      pids+=($!)
    done
  done
  wait "${pids[@]}"
  el "collect: $(cat /tmp/demos/t*/episodes.jsonl | wc -l) demonstrations"
  for t in $(seq 0 9); do echo "task $t: $(cat /tmp/demos/t$t-*/episodes.jsonl | wc -l)"; done
  "$B" merge-demos --out /tmp/demos/all /tmp/demos/t[0-9]-*
  el "merge rc=$? $(du -sh /tmp/demos/all | cut -f1)"
  [ -s /tmp/demos/all/episodes.jsonl ] || exit 1
  train
  cp /tmp/demos/all/episodes.jsonl "$OUT/episodes.jsonl"
  [ -n "${STOP_AT:-}" ] || bc_eval
elif [ "$STAGE" = resume ]; then
  # A time budget cannot resume (train-policy refuses --time-budget-s with --resume): the total comes from STEPS.
  [ -n "${STEPS:-}" ] || { el "STAGE=resume needs STEPS (the total the STAGE=train call was given)"; exit 1; }
  [ -f /tmp/bc.ckpt ] && [ -s /tmp/demos/all/episodes.jsonl ] || { el "no checkpoint or demonstrations in /tmp: the machine is not the one STAGE=train ran on"; exit 1; }
  train --resume
  bc_eval
else
  W=.bcdev/bc.safetensors
  mkdir -p /tmp/pdata
  shards probe "${PROBE_S:-140}" "$B" collect-probe-data --weights "$W" --suite "$S" --perturbed \
    --categories "${PROBE_CATEGORIES:-camera,robot_init,language,light,sensor_noise}" \
    --inits "${PROBE_INITS:-25..40}" --max-steps "${PROBE_STEPS:-160}" --shard "{}/$P" --out /tmp/pdata --quiet
  el "probe data: $(ls /tmp/pdata/*.pafr | wc -l) shard files, $(du -sh /tmp/pdata | cut -f1)"
  timeout "${SWEEP_S:-150}" "$B" train-probe --data /tmp/pdata --sweep --out-dir /tmp/sweep --device cuda \
    --epochs "${PROBE_EPOCHS:-40}" --pca "${PROBE_PCA:-256}" --hidden "${PROBE_HIDDEN:-512,256}" \
    --test-fraction "${PROBE_TEST:-0.1}" --quiet
  el "sweep rc=$?"
  cp /tmp/sweep/table5.csv /tmp/sweep/table5.md "$OUT/" 2>/dev/null
  read -r BEST LAYER < <(python3 - <<'PY'
import csv
rows = [r for r in csv.DictReader(open("/tmp/sweep/table5.csv")) if (r.get("r_squared") or "").strip()]
best = max(rows, key=lambda r: float(r["r_squared"]))
print(best["file"], best["layer"])
PY
)
  el "best probe: $BEST (layer $LAYER)"
  cp "/tmp/sweep/$BEST" "$OUT/probe.safetensors"
  # The manifest built beside the bundle (a device-built one would draw from the bundled textures only).
  cp .bcdev/manifest.json /tmp/manifest.json
  mkdir -p /tmp/bench
  shards bench "${BENCH_S:-240}" "$B" eval --manifest /tmp/manifest.json --weights "$W" \
    --probe "$OUT/probe.safetensors" --shard "{}/$P" --out "/tmp/bench/r{}.jsonl" \
    --trace /tmp/bench/traces --quiet
  "$B" merge --manifest /tmp/manifest.json --out "$OUT/results.jsonl" --allow-missing --results /tmp/bench/r*.jsonl
  el "bench merge rc=$? $(wc -l < "$OUT/results.jsonl") records"
  "$B" report --results "$OUT/results.jsonl" --out /tmp/report --table5 /tmp/sweep/table5.csv
  cp /tmp/report/report.md "$OUT/"; cp /tmp/manifest.json "$OUT/"
  tar czf "$OUT/traces.tgz" -C /tmp/bench traces
fi
rm -f "$OUT"/*.ckpt
ls -la "$OUT"
