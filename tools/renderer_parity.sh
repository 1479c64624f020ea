#!/bin/bash
# Renderer parity on the GPU machine (issue 17). Pack .bcdev/ first: tools/bc_gpu/bundle.sh (binary, libmujoco),
# plus render_golden (xz) and the libero_spatial golden (sim-libero/tests/golden/render_libero_spatial_0_0.*) in
# .bcdev/golden; copy this script to .bcdev/parity.sh.
# What it does: the goldens' images on NVIDIA EGL against robosuite's
# (Mesa) renders, and bc-eval of the shipped weights on NVIDIA for the same 100 nominal episodes run on
# llvmpipe on the CPU machine. Run from the repo root with carry [".bcdev", ".gl"].
# B=DIR takes the bundle from DIR instead of .bcdev (the same files: deps.tar.xz, probeact.xz, libmujoco.so.xz,
# render_golden.xz, golden/), e.g. a LIBERO-plus bundle of deploy/liberoplus/bundle.sh with these added, so that
# one device call carries one bundle for both runs.
set -u
B=${B:-.bcdev}  # BC_S: seconds the bc-eval processes may run (default 400)
T0=$(date +%s); el() { echo "[$(( $(date +%s) - T0 )) s] $*"; }
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
exec > >(tee "$OUT/log.txt") 2>&1
for f in .gl/*.deb; do dpkg -x "$f" / 2>/dev/null; done; ldconfig 2>/dev/null
unxz() { python3 -c "import lzma,shutil,sys; shutil.copyfileobj(lzma.open(sys.argv[1]), open(sys.argv[2], 'wb'))" "$1" "$2"; }
mkdir -p /tmp/deps /tmp/bin
unxz $B/deps.tar.xz /tmp/deps.tar && tar xf /tmp/deps.tar -C /tmp/deps && rm /tmp/deps.tar
unxz $B/probeact.xz /tmp/bin/probeact && chmod +x /tmp/bin/probeact
unxz $B/render_golden.xz /tmp/bin/render_golden && chmod +x /tmp/bin/render_golden
unxz $B/libmujoco.so.xz /tmp/bin/libmujoco.so.3.17.0
TORCH=$(python3 -c "import torch,os;print(os.path.dirname(torch.__file__))")
export LD_LIBRARY_PATH=$TORCH/lib:/tmp/bin:${LD_LIBRARY_PATH:-}
export LD_PRELOAD=$TORCH/lib/libtorch_cuda.so
export PROBEACT_DEPS=/tmp/deps MUJOCO_GL=egl OMP_NUM_THREADS=1
V=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
[ -f $V ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$V
nvidia-smi -L; nproc; el "setup done"
mkdir -p /tmp/img; /tmp/bin/render_golden $B/golden /tmp/img > "$OUT/render_golden.txt" 2>&1; cat "$OUT/render_golden.txt"
cp /tmp/img/*spatial*.png "$OUT/" 2>/dev/null
el "render_golden done"
pids=()
for t in $(seq 0 9); do
  timeout "${BC_S:-400}" /tmp/bin/probeact bc-eval --weights eval/weights/bc_spatial.safetensors --suite libero_spatial \
    --tasks "$t" --inits 0..10 --out "/tmp/bc-$t.jsonl" --quiet > "/tmp/log-bc-$t" 2>&1 &
  pids+=($!)
done
wait "${pids[@]}"
cat /tmp/bc-*.jsonl > "$OUT/bc_nvidia.jsonl"
tail -n 3 /tmp/log-bc-* | head -40
el "bc-eval done: $(wc -l < "$OUT/bc_nvidia.jsonl") lines"
