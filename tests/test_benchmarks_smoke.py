"""The benchmarks run (quick form): they must not rot. Their numbers are not asserted here."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_benchmarks_quick_run():
    out = subprocess.run([sys.executable, "-m", "benchmarks", "--quick"], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    assert "x bare mj_step" in out.stdout and "pairs/s" in out.stdout
    assert "divisions/s on one core (measured)" in out.stdout
    assert "recorded / unrecorded" in out.stdout
    assert "vortex tier in the loop" in out.stdout
