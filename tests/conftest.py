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


def rrd_entities(path, timeline: str = "frame") -> dict:
    """{entity path: [rows on ``timeline``, {component column: [values per row]}]} of a Rerun
    recording, read with rerun's own reader (``rerun.chunk.RrdReader``)."""
    from rerun.chunk import RrdReader

    out = {}
    for ch in RrdReader(path).stream().to_chunks():
        batch = ch.to_record_batch()
        rows, counts = out.setdefault(ch.entity_path, [0, {}])
        out[ch.entity_path][0] = rows + (ch.num_rows if timeline in ch.timeline_names else 0)
        for name in batch.schema.names:
            if ":" in name:
                col = batch.column(name).to_pylist()
                counts.setdefault(name, []).extend(len(v) if isinstance(v, list) else 1 for v in col)
    return out


def rrd_values(path, entity: str, column: str, timeline: str) -> list[tuple]:
    """[(time on ``timeline``, value)] of one component column of one entity, in time order."""
    from rerun.chunk import RrdReader

    rows = []
    for ch in RrdReader(path).stream().to_chunks():
        if ch.entity_path != entity or timeline not in ch.timeline_names:
            continue
        batch = ch.to_record_batch()
        if column in batch.schema.names:
            rows += zip(batch.column(timeline).to_pylist(), batch.column(column).to_pylist())
    return sorted(rows, key=lambda r: r[0])
