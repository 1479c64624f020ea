#!/bin/bash
# Packs what deploy/liberoplus/run.sh needs into DIR (default .lpdev/, git-ignored): the stripped `probeact`, libmujoco,
# the manifest, and exactly the files under .deps/ that evaluating the manifest opens (found by tracing
# `probeact eval --max-steps 1` over every episode with strace, opened or only checked to exist: BDDLs, init files, scene/object XMLs, meshes,
# textures; libtorch and libmujoco excluded), xz-compressed. The device call carries at most 64 MiB.
# Usage (repo root): deploy/liberoplus/bundle.sh MANIFEST [DIR]
#   BIN=path/to/probeact  use this binary instead of building the release one (e.g. a debug build to test here)
#   FILES=list            pack these files under .deps/ (one path per line, relative to .deps/) instead of tracing
# Tracing costs one short episode per manifest entry (~0.7 s each with 2 jobs on the 2-core CPU machine).
set -euo pipefail
M=${1:?usage: bundle.sh MANIFEST [DIR]}
D=${2:-.lpdev}
ROOT=$(pwd)
[ -d .deps ] || { echo "run from the repo root (no .deps/)" >&2; exit 1; }
if [ -z "${BIN:-}" ]; then
  T=${CARGO_TARGET_DIR:-$ROOT/target}
  cargo build -p probeact-eval --release --bin probeact
  BIN=$T/release/probeact
fi
[ "$D" = .lpdev ] && { grep -qx '/.lpdev/' .git/info/exclude || echo /.lpdev/ >> .git/info/exclude; }
mkdir -p "$D"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cp "$BIN" "$W/probeact" && strip "$W/probeact" 2>/dev/null || true
if [ -n "${FILES:-}" ]; then
  # A list made earlier (paths under .deps/, one per line), e.g. the union of traces of parts of a manifest.
  cp "$FILES" "$W/files"
else
  command -v strace >/dev/null || { echo "needs strace (apt-get install strace)" >&2; exit 1; }
  # --seccomp-bpf stops the tracee only at the traced calls: tracing then costs next to nothing (0.7 s per
  # episode on 2 jobs here, as without strace; without it, 2-6 s).
  SECCOMP=--seccomp-bpf
  strace -f --seccomp-bpf -o /dev/null true 2>/dev/null || SECCOMP=
  strace -f -qq $SECCOMP -e trace=openat,newfstatat,statx,access,faccessat,faccessat2,stat,lstat -o "$W/trace" "$W/probeact" eval --manifest "$M" --policy expert --oracle \
    --max-steps 1 --arms baseline --jobs 2 --quiet --out "$W/trace.jsonl"
  grep -o "\"$ROOT/.deps/[^\"]*\"" "$W/trace" | tr -d '"' | sort -u \
    | grep -v -e '/libtorch/' -e '/mujoco/lib/' -e '/nvidia/' -e '/venv-' \
    | while read -r f; do [ -f "$f" ] && echo "${f#"$ROOT"/.deps/}"; done > "$W/files"
fi
(cd .deps && tar cf "$W/deps.tar" -T "$W/files")
rm -f "$D"/deps.tar.xz "$D"/probeact.xz "$D"/libmujoco.so.xz
xz -T2 -6 < "$W/deps.tar" > "$D/deps.tar.xz"
xz -T2 -6 -c "$W/probeact" > "$D/probeact.xz"
xz -T2 -6 -c .deps/mujoco/lib/libmujoco.so.3.* > "$D/libmujoco.so.xz"
cp "$M" "$D/manifest.json"
cp deploy/liberoplus/run.sh "$D/run.sh"
echo "$(wc -l < "$W/files") files from .deps/; $(du -sh "$D" | cut -f1) in $D" >&2
# A device call carries the working tree (tracked and untracked-not-ignored files) and the bundle, 64 MiB in
# all. Say when this bundle and the tree are over that, with the largest tracked files.
tree=$(git ls-files -z --cached --others --exclude-standard | xargs -0 stat -c %s 2>/dev/null | awk '{s+=$1} END {print s+0}')
bundle=$(du -sb "$D" | cut -f1)
if [ $((tree + bundle)) -gt $((64 * 1024 * 1024)) ]; then
  echo "warning: the working tree ($((tree / 1048576)) MiB) and $D ($((bundle / 1048576)) MiB) are over the 64 MiB a device call carries; the largest tracked files:" >&2
  # `|| true`: head closing the pipe early is SIGPIPE for sort, which pipefail would make this script's status.
  git ls-files -z | xargs -0 stat -c '%s %n' 2>/dev/null | sort -rn | head -n 5 >&2 || true
  echo "deploy/liberoplus/slim.sh removes what a call never reads from the working tree (slim.sh restore brings it back)" >&2
fi
