#!/bin/bash
# Before a device call: a call carries the working tree (tracked and untracked-not-ignored files) and its
# `carry` paths, at most 64 MiB in all, and the records under results/ have grown past what leaves room for a
# bundle. `slim.sh` removes from the working tree the tracked files a GPU call never reads: everything under
# results/ (put a resume tar into the bundle folder first), videos, and any other tracked file over 1 MB but
# the shipped weights. `slim.sh restore` checks out again exactly the tracked files that are missing, touching
# nothing else (an uncommitted edit survives; `git checkout -- .` would revert it). Prints the sizes.
#   deploy/liberoplus/slim.sh [slim|restore]
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
# stat fails on the files already removed (xargs then exits 123): that is expected, not an error.
tracked() { git ls-files -z | xargs -0 stat -c '%s %n' 2>/dev/null || true; }
size() { tracked | awk '{s+=$1} END {printf "%.1f MB", s/1e6}'; }
case "${1:-slim}" in
  slim)
    git ls-files -z results | xargs -0 -r rm -f
    git ls-files -z '*.mp4' | xargs -0 -r rm -f
    tracked | awk '$1 > 1000000 {print $2}' \
      | { grep -v '^eval/weights/' || true; } | xargs -r rm -f
    echo "tracked files left in the working tree: $(size); missing: $(git ls-files -d | wc -l) (restore: $0 restore)"
    ;;
  restore)
    git ls-files -d -z | xargs -0 -r git checkout --
    echo "restored; tracked files: $(size), missing: $(git ls-files -d | wc -l)"
    ;;
  *) echo "usage: $0 [slim|restore]" >&2; exit 2 ;;
esac
