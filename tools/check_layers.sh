#!/usr/bin/env bash
# The light layers stay light: a crate that takes the ProbeAct loop (probeact-loop: Policy, RemoteVla,
# Intervention, the episode loop) and the probe without its `torch` feature must not pull a simulator,
# libtorch, an image or video encoder, a command-line parser, or rerun's SDK (probeact-eval's `rerun`
# feature). `.ci/run` runs this; so can anyone.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
heavy='^(mujoco-rs|tch|torch-sys|gif|png|color_quant|openh264|openh264-sys2|mp4|plotters|clap|re_sdk|re_types|re_log_encoding|probeact-sim-libero|probeact-eval) '
fail=0
check() {
  local what="$1"; shift
  local found
  found=$(cargo tree "$@" -e normal --prefix none --no-dedupe 2>/dev/null | grep -E "$heavy" | sort -u || true)
  if [ -n "$found" ]; then
    echo "check_layers: $what pulls heavy dependencies:"; echo "$found" | sed 's/^/  /'; fail=1
  else
    echo "check_layers: $what: no mujoco-rs, tch, gif, png, openh264, mp4, plotters, clap or rerun in its tree"
  fi
}
check "probeact-loop" -p probeact-loop
check "probeact-probe --no-default-features" -p probeact-probe --no-default-features
for c in probeact-cbf probeact-tracker probeact-fsm probeact-taskparse; do check "$c" -p "$c"; done
exit "$fail"
