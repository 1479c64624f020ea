#!/usr/bin/env bash
# The Python package end to end, as `.ci/run` runs it: a venv from PyPI (pinned; in the ignored .deps/),
# the wheel built by the one documented command, `pip install` of that wheel, then pytest.
#
#   python/ci.sh            # venv + wheel + install + tests
#   python/ci.sh wheel      # only build the wheel into .deps/wheels/
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.deps/venv-py"
WHEELS="$ROOT/.deps/wheels"
# ziglang: maturin links with zig against glibc 2.17 stubs, so the wheel is manylinux2014 (glibc >= 2.17),
# whatever glibc the build machine has.
PINS=("maturin[zig]==1.16.0" ziglang==0.17.1 pytest==9.2.0 numpy==2.4.6 mypy==2.5.0)

if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -m pip --version >/dev/null 2>&1; then
  rm -rf "$VENV"
  python3 -m venv "$VENV"
fi
# pip only downloads what the venv lacks at the pinned versions.
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "${PINS[@]}"

# The one documented command (README): an abi3 manylinux2014 wheel for CPython >= 3.9, no libtorch.
# maturin finds zig as `python3 -m ziglang`: the venv's python first on PATH.
rm -rf "$WHEELS"
PATH="$VENV/bin:$PATH" maturin build --release --zig --compatibility manylinux2014 \
  --manifest-path python/Cargo.toml --out "$WHEELS"
wheel=$(ls "$WHEELS"/probeact-*.whl)
echo "wheel: $wheel ($(du -k "$wheel" | cut -f1) kB)"
[ "${1:-}" = wheel ] && exit 0

"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheel"
# From another folder, so `import probeact` is the installed wheel, not the source tree.
cd "$ROOT/python/tests"
PYTHONDONTWRITEBYTECODE=1 "$VENV/bin/python" -m pytest -q -p no:cacheprovider .
