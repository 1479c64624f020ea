#!/usr/bin/env bash
# Looks at a report.html in a real headless browser: Debian's chromium-headless-shell (installed by apt if
# missing; no GPU, no display needed) writes a PNG screenshot of the page.
#
#   tools/report_screenshot.sh results/spatial-default-2026-12-14/report.html shot.png [WIDTHxHEIGHT]
set -euo pipefail
page="${1:?usage: $0 REPORT.html OUT.png [WIDTHxHEIGHT]}"
out="${2:?usage: $0 REPORT.html OUT.png [WIDTHxHEIGHT]}"
size="${3:-1200x4000}"
[ -f "$page" ] || { echo "no such page: $page" >&2; exit 2; }
if ! command -v chromium-headless-shell >/dev/null; then
  sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends chromium-headless-shell
fi
abs="$(cd "$(dirname "$page")" && pwd)/$(basename "$page")"
out_abs="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")"
profile="$(mktemp -d)"; trap 'rm -rf "$profile"' EXIT
chromium-headless-shell --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$profile" \
  --window-size="${size/x/,}" --screenshot="$out_abs" "file://$abs" 2>"$profile/log" \
  || { cat "$profile/log" >&2; exit 1; }
[ -s "$out_abs" ] || { echo "no screenshot written" >&2; cat "$profile/log" >&2; exit 1; }
echo "$out"
