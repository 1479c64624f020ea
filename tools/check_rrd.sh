#!/usr/bin/env bash
# Checks rerun recordings (`--rerun`) with rerun's own CLI from PyPI (`rerun-sdk`, installed into
# .deps/venv-rerun if no `rerun` is on PATH): `rerun rrd print` must read the file (migrating it to the CLI's
# version), and the migrated copy must pass `rerun rrd verify`. Prints the entities per file.
# (`verify` alone rejects a file from re_sdk 0.27 for lacking the footer newer versions write; the viewer and
# `migrate` add it.) A stream cut short reads as far as it goes; `eval/tests/rerun.rs` checks whole files.
#
#   tools/check_rrd.sh ep.rrd [more.rrd ...]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
[ $# -gt 0 ] || { echo "usage: $0 FILE.rrd ..." >&2; exit 2; }
rerun=$(command -v rerun || true)
if [ -z "$rerun" ]; then
  rerun=.deps/venv-rerun/bin/rerun
  if [ ! -x "$rerun" ]; then
    python3 -m venv .deps/venv-rerun
    .deps/venv-rerun/bin/pip install -q "rerun-sdk==0.41.0"
  fi
fi
export RERUN_ANALYTICS=off
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
k=0
for f in "$@"; do
  k=$((k + 1)); copy="$tmp/$k.rrd" # its own name: migrate keeps a `<name>.backup.rrd` beside it
  entities=$("$rerun" rrd print "$f" 2>/dev/null | sed -n 's/^Chunk(.*) - \(\/[^ ]*\) - data columns.*/\1/p' | sort -u) \
    || { echo "$f: rerun rrd print failed" >&2; exit 1; }
  [ -n "$entities" ] || { echo "$f: no entities" >&2; exit 1; }
  cp "$f" "$copy"
  "$rerun" rrd migrate "$copy" >/dev/null 2>&1 || { echo "$f: migrate failed" >&2; exit 1; }
  "$rerun" rrd verify "$copy" >/dev/null 2>&1 || { echo "$f: verify failed after migrating" >&2; exit 1; }
  echo "$f: $(wc -l <<<"$entities") entities, verified: $(tr '\n' ' ' <<<"$entities")"
done
