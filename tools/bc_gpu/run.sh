#!/bin/bash
# Device run: collect demonstrations, train BcPolicy on CUDA, evaluate it; everything under $OUT comes back.
# Knobs (environment): SUITE, DEMOS (per task), COLLECT_S, TRAIN_S, EVAL_S (0 skips), JOBS, BATCH, LR, TRAIN_CFG.
# Run from the repo root on the device machine with carry [".bcdev", ".gl"]; see tools/bc_gpu/README.md.
set -u
T0=$(date +%s)
el() { echo "[$(( $(date +%s) - T0 )) s] $*"; }
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT"
exec > >(tee "$OUT/log.txt") 2>&1
for f in .gl/*.deb; do dpkg -x "$f" / 2>/dev/null; done; ldconfig 2>/dev/null
mkdir -p /tmp/deps && tar xzf .bcdev/deps.tar.gz -C /tmp/deps
TORCH=$(python3 -c "import torch,os;print(os.path.dirname(torch.__file__))")
export LD_LIBRARY_PATH=$TORCH/lib:$PWD/.bcdev:${LD_LIBRARY_PATH:-}
export LD_PRELOAD=$TORCH/lib/libtorch_cuda.so
export PROBEACT_DEPS=/tmp/deps MUJOCO_GL=egl
V=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
[ -f $V ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$V
B=$PWD/.bcdev/probeact
nvidia-smi -L; nproc; free -g | head -2
el "setup done"
smoke() { timeout 60 $B collect-demos --suite ${SUITE:-libero_spatial} --tasks 0 --demos 1 --max-steps 3 --attempts 1 --out /tmp/smoke$1 --quiet; }
if ! smoke 1; then
  echo "smoke failed; ldd:"; ldd $B | grep -i "not found"; ls /usr/local/nvidia/share/glvnd/egl_vendor.d/ 2>&1
  unset __EGL_VENDOR_LIBRARY_FILENAMES; smoke 2 || { export EGL_PLATFORM=surfaceless; smoke 3 || exit 1; }
fi
el "smoke ok"
J=${JOBS:-15}
timeout ${COLLECT_S:-120} $B collect-demos --suite ${SUITE:-libero_spatial} --demos ${DEMOS:-100} --jobs $J --out /tmp/demos --quiet
el "collect rc=$? episodes=$(wc -l < /tmp/demos/episodes.jsonl) bytes=$(du -sb /tmp/demos | cut -f1)"
# (demos.json / episodes.jsonl stay on the machine: the device returns at most 8 files)
[ -s /tmp/demos/episodes.jsonl ] || exit 1
$B train-policy --data /tmp/demos --out "$OUT/bc.safetensors" --checkpoint /tmp/bc.ckpt --device cuda --f16 \
  --time-budget-s ${TRAIN_S:-180} --batch-size ${BATCH:-256} --lr ${LR:-5e-4} --log-every 250 --checkpoint-every 0 \
  ${TRAIN_CFG:+--train-config $TRAIN_CFG}
el "train rc=$?"
[ -f "$OUT/bc.safetensors" ] || exit 1
[ "${EVAL_S:-100}" != 0 ] && timeout ${EVAL_S:-100} $B bc-eval --weights "$OUT/bc.safetensors" --suite ${SUITE:-libero_spatial} --jobs 16 \
  --out "$OUT/eval.jsonl" --quiet
el "eval rc=$?"
# Probe stage (PROBE_S > 0): BcPolicy rollouts with every layer's pooled hidden states, the Table 5 sweep on
# CUDA, and the best (layer, pooling) probe as probe.safetensors. Sized to fit the 16 MiB per-file limit.
if [ "${PROBE_S:-0}" != 0 ]; then
  timeout ${PROBE_S} $B collect-probe-data --weights "$OUT/bc.safetensors" --suite ${SUITE:-libero_spatial} \
    --inits 0..50 --jobs $J --out /tmp/pdata --max-steps ${PROBE_STEPS:-160} --quiet
  el "probe data rc=$? $(du -sh /tmp/pdata | cut -f1)"
  timeout ${SWEEP_S:-150} $B train-probe --data /tmp/pdata --sweep --out-dir /tmp/sweep --device cuda \
    --epochs ${PROBE_EPOCHS:-40} --pca ${PROBE_PCA:-256} --hidden ${PROBE_HIDDEN:-512,256} --quiet
  el "sweep rc=$?"
  cp /tmp/sweep/table5.csv /tmp/sweep/table5.md "$OUT/" 2>/dev/null
  BEST=$(python3 - <<'PY'
import csv
rows = [r for r in csv.DictReader(open("/tmp/sweep/table5.csv")) if (r.get("r_squared") or "").strip()]
best = max(rows, key=lambda r: float(r["r_squared"]))
print(best["file"])
PY
)
  el "best probe: $BEST"; cp "/tmp/sweep/$BEST" "$OUT/probe.safetensors" && cp "/tmp/sweep/$BEST".json "$OUT/" 2>/dev/null
fi
rm -f "$OUT"/*.ckpt
ls -la "$OUT"
