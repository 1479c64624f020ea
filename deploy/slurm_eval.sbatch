#!/bin/bash
# A Slurm array job: each array task runs one deterministic shard of the manifest; `probeact eval` reads
# SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT itself. Rerunning a task resumes its own results file.
# Submit:  sbatch --array=0-15 deploy/slurm_eval.sbatch manifest.json results/
# Then:    probeact merge --manifest manifest.json --results results/shard-*.jsonl --out results/all.jsonl
# Arguments after the first two go to `probeact eval` as they are (e.g. --policy expert --oracle --max-steps 30);
# sbatch options on the command line override the #SBATCH lines below (tools/slurm_local.sh's one 2-core node
# needs --cpus-per-task=1 or 2).
#SBATCH --job-name=probeact-eval
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=12:00:00
#SBATCH --output=probeact-eval-%A_%a.log
set -euo pipefail
MANIFEST=${1:?manifest.json}
OUTDIR=${2:?results directory}
mkdir -p "$OUTDIR"
# PROBEACT_DEPS must point at a ./setup.sh-populated .deps folder visible on the compute nodes.
exec probeact eval --manifest "$MANIFEST" --weights "${WEIGHTS:-eval/weights/bc_spatial.safetensors}" \
  --probe "${PROBE:-eval/weights/probe_spatial.safetensors}" ${PROBE_LAYER:+--probe-layer "$PROBE_LAYER"} \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "$OUTDIR/shard-${SLURM_ARRAY_TASK_ID}.jsonl" --quiet "${@:3}"
