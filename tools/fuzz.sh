#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ for a bounded time and exits non-zero if any of them crashes.
#
#   tools/fuzz.sh [seconds-per-target] [target ...]     (default 60 s, all targets)
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz --locked`). Seeds: fuzz/seeds/<target>/
# (committed) and, for `bddl` and `taskparse`, the LIBERO BDDL files and their instructions that ./setup.sh put
# under .deps/libero/bddl_files. Corpora grow in fuzz/corpus/<target>/, crashes land in fuzz/artifacts/<target>/
# (both git-ignored); each target's last libFuzzer lines are written to fuzz/logs/<target>.log. A crash found
# here becomes a named regression test in the crate that owns the code.
set -euo pipefail

secs=${1:-60}
shift || true
case $secs in '' | *[!0-9]*)
    echo "usage: $0 [seconds-per-target] [target ...]" >&2
    exit 2
    ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root/fuzz"
if [ "$#" -gt 0 ]; then
    targets=("$@")
else
    mapfile -t targets < <(cargo +nightly fuzz list)
fi

seed() { # target: fills fuzz/corpus/<target> from the seeds, without overwriting what it already holds
    local t=$1 dir=corpus/$1 bddl=$root/.deps/libero/bddl_files
    mkdir -p "$dir"
    if [ -d "seeds/$t" ]; then cp -n seeds/"$t"/* "$dir"/; fi
    if [ -d "$bddl" ]; then
        case $t in
        bddl) # a few files of every suite
            for s in "$bddl"/*/; do
                find "$s" -name '*.bddl' | sort | sed -n '1,2p' | while read -r f; do
                    cp -n "$f" "$dir/$(basename "$(dirname "$f")")_$(basename "$f")"
                done
            done
            ;;
        taskparse) # the instructions of those files
            find "$bddl" -name '*.bddl' | sort | sed -n '1,200p' | while read -r f; do
                sed -n 's/.*(:language \(.*\))[[:space:]]*$/\1/p' "$f" | sed -n '1p' >"$dir/lang_$(basename "$f" .bddl).txt"
            done
            ;;
        esac
    fi
}

cargo +nightly fuzz build
mkdir -p logs
failed=()
for t in "${targets[@]}"; do
    seed "$t"
    echo "== $t: ${secs} s"
    # -timeout: one input taking over 10 s is a hang, reported as a crash; -rss_limit_mb bounds memory.
    if cargo +nightly fuzz run "$t" "corpus/$t" -- -max_total_time="$secs" -timeout=10 \
        -rss_limit_mb=2048 -print_final_stats=1 >"logs/$t.full.log" 2>&1; then
        status=ok
    else
        status=CRASH
        failed+=("$t")
    fi
    { grep -E '^#[0-9]+.*(DONE|pulse|NEW)' "logs/$t.full.log" | tail -n 1 || true
      grep -E '^stat::' "logs/$t.full.log" || true
      grep -E 'panicked|ERROR: |SUMMARY|Test unit written' "logs/$t.full.log" || true
    } | tee "logs/$t.log"
    echo "== $t: $status (corpus $(find "corpus/$t" -type f | wc -l) inputs)"
done
if [ "${#failed[@]}" -gt 0 ]; then
    echo "crashed: ${failed[*]} (inputs in fuzz/artifacts/)" >&2
    exit 1
fi
echo "all targets ran ${secs} s without a crash"
