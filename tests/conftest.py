import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("VOXWALK_CACHE", str(ROOT / ".pytest_cache" / "voxwalk"))


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


def run_cli(*args: str, check: bool = False):
    """Run ``python -m voxwalk.cli ARGS`` in a subprocess; returns CompletedProcess."""
    import subprocess

    proc = subprocess.run([sys.executable, "-m", "voxwalk.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"voxwalk {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return proc
