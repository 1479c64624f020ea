#!/usr/bin/env bash
# Checks MP4s with an independent decoder: Debian's ffprobe (ffmpeg, installed by apt if missing) must find one
# H.264 video stream and decode every frame. Prints codec, profile, size, frames and duration per file.
#
#   tools/check_mp4.sh ep.mp4 [more.mp4 ...]
set -euo pipefail
[ $# -gt 0 ] || { echo "usage: $0 FILE.mp4 ..." >&2; exit 2; }
if ! command -v ffprobe >/dev/null; then
  sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends ffmpeg
fi
for f in "$@"; do
  info="$(ffprobe -v error -count_frames -select_streams v:0 \
    -show_entries stream=codec_name,profile,width,height,nb_read_frames,nb_frames,duration,pix_fmt \
    -of default=noprint_wrappers=1 "$f")" || { echo "$f: ffprobe failed" >&2; exit 1; }
  grep -q '^codec_name=h264$' <<<"$info" || { echo "$f: not H.264: $info" >&2; exit 1; }
  # Decode every frame; any decoder error fails the check.
  errs="$(ffmpeg -v error -i "$f" -f null - 2>&1)" || { echo "$f: decoding failed: $errs" >&2; exit 1; }
  [ -z "$errs" ] || { echo "$f: decoder errors: $errs" >&2; exit 1; }
  echo "$f: $(tr '\n' ' ' <<<"$info")"
done
