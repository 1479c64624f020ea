#!/bin/bash
# Runs a bundle of deploy/liberoplus/bundle.sh: `probeact eval` on its manifest as P processes (one per
# simulator: NVIDIA's EGL display is one per process), shard i/P each, for at most BUDGET_S seconds, resuming from
# the results of earlier calls, and packs every shard's results into $OUT/results.tar (the device returns at most 8
# files). The same script runs on the CPU machine (software GL): the results say which renderer ran each episode.
#   bash DIR/run.sh                 (DIR defaults to this script's folder; the device call carries it)
# Environment: OUT (default /tmp/lp-out), P (processes, default nproc), BUDGET_S (default 540: a device call
#   is at most 600 s), RESUME (an earlier call's results.tar, default DIR/results.tar if present),
#   EVAL_ARGS (the policy and arms, default "--policy expert --oracle --arms baseline").
# The shard count must stay the same between calls (each shard's file resumes only its own episodes).
set -u
DIR=$(cd "$(dirname "$0")" && pwd)
OUT=${OUT:-/tmp/lp-out}
CORES=$(nproc)
P=${P:-$CORES}
BUDGET_S=${BUDGET_S:-540}
RESUME=${RESUME:-$DIR/results.tar}
EVAL_ARGS=${EVAL_ARGS:---policy expert --oracle --arms baseline}
T0=$(date +%s)
mkdir -p "$OUT"
W=$(mktemp -d)
unxz() { python3 -c "import lzma,shutil,sys; shutil.copyfileobj(lzma.open(sys.argv[1]), open(sys.argv[2], 'wb'))" "$1" "$2"; }
mkdir -p "$W/deps" "$W/bin" "$W/res"
unxz "$DIR/deps.tar.xz" "$W/deps.tar" && tar xf "$W/deps.tar" -C "$W/deps" && rm "$W/deps.tar"
unxz "$DIR/probeact.xz" "$W/bin/probeact" && chmod +x "$W/bin/probeact"
unxz "$DIR/libmujoco.so.xz" "$W/bin/libmujoco.so.3.17.0"
ln -sf libmujoco.so.3.17.0 "$W/bin/libmujoco.so"
if [ -f "$RESUME" ]; then
  tar xf "$RESUME" -C "$W/res"
  [ -f "$W/res/shards" ] && [ "$(cat "$W/res/shards")" != "$P" ] && { echo "results of P=$(cat "$W/res/shards"), not $P" >&2; exit 1; }
  echo "resuming: $(cat "$W"/res/shard-*.jsonl 2>/dev/null | grep -c '"arm"') records"
fi
echo "$P" > "$W/res/shards"
before=$(cat "$W"/res/shard-*.jsonl 2>/dev/null | grep -c '"arm"')
# libtorch: the machine's PyTorch where there is one (the GPU machine); else the binary's own rpath (here).
TORCH=$(python3 -c "import torch,os;print(os.path.dirname(torch.__file__))" 2>/dev/null || true)
[ -n "$TORCH" ] && export LD_LIBRARY_PATH=$TORCH/lib:${LD_LIBRARY_PATH:-}
export LD_LIBRARY_PATH=$W/bin:${LD_LIBRARY_PATH:-} PROBEACT_DEPS=$W/deps MUJOCO_GL=egl OMP_NUM_THREADS=1
V=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
if [ -f $V ]; then
  # The GPU machine has NVIDIA's EGL vendor library but no libglvnd (libEGL.so.1): Debian's debs, carried in
  # .gl/ (fetched once as tools/bc_gpu/README.md says), unpacked there as in tools/bc_gpu/run.sh. Only where NVIDIA's EGL is.
  for f in .gl/*.deb "$DIR"/../.gl/*.deb; do [ -f "$f" ] && dpkg -x "$f" / 2>/dev/null; done
  ldconfig 2>/dev/null || true
  export __EGL_VENDOR_LIBRARY_FILENAMES=$V
fi
left=$(( BUDGET_S - ($(date +%s) - T0) - 20 ))
pids=()
for i in $(seq 0 $((P - 1))); do
  # SIGINT: eval finishes nothing half-written (each record is appended when its episode ends).
  # shellcheck disable=SC2086
  timeout -s INT -k 15 "$left" "$W/bin/probeact" eval --manifest "$DIR/manifest.json" $EVAL_ARGS \
    --shard "$i/$P" --jobs 1 --quiet --out "$W/res/shard-$i.jsonl" > "$W/log-$i" 2>&1 &
  pids+=($!)
done
wait "${pids[@]}"
tail -n 3 "$W"/log-* | grep -v '^$' | head -n 40
done_n=$(cat "$W"/res/shard-*.jsonl 2>/dev/null | grep -c '"arm"')
total=$(python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]))['episodes']))" "$DIR/manifest.json")
(cd "$W/res" && tar cf "$OUT/results.tar" shards $(ls shard-*.jsonl 2>/dev/null))
el=$(( $(date +%s) - T0 ))
new=$(( done_n - before ))
echo "$done_n records of $total episodes x arms ($new new in ${el} s: $(( new * 3600 / (el > 0 ? el : 1) )) per hour with the start) on $P processes, $CORES cores; $OUT/results.tar"
rm -rf "$W"
