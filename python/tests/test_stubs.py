"""The type stubs say what the module is: mypy's stubtest compares `_probeact.pyi` with the installed
extension (names, signatures, defaults), and mypy type-checks the example against them."""

import pathlib
import subprocess
import sys

import pytest

# python/ci.sh installs mypy (pinned); elsewhere these two are skipped, not failed.
pytest.importorskip("mypy")

HERE = pathlib.Path(__file__).parent


def run(*args):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=HERE, timeout=300)


def test_the_stubs_match_the_extension_module():
    out = run("mypy.stubtest", "probeact._probeact", "--allowlist", str(HERE / "stubtest_allowlist.txt"))
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_example_type_checks_against_the_stubs():
    out = run("mypy", "--check-untyped-defs", "--no-incremental", str(HERE.parent / "examples" / "wrap_policy.py"))
    assert out.returncode == 0, out.stdout + out.stderr
