"""The hand-written stubs of `glider_gym._core` match the compiled module (mypy.stubtest)."""

import subprocess
import sys
from pathlib import Path


def test_core_stubs_match_runtime():
    allow = Path(__file__).parent / "stubtest_allowlist.txt"
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "glider_gym._core", "--allowlist", str(allow)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
