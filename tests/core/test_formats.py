import cv2
import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.formats.atomic import atomic_path, atomic_write_json
from voxwalk.formats.pfm import read_pfm, write_pfm


def test_pfm_roundtrip_and_opencv_reads_it(tmp_path):
    rng = np.random.default_rng(0)
    a = rng.random((7, 5)).astype(np.float32)
    a[2, 3] = np.inf
    p = write_pfm(tmp_path / "d.pfm", a)
    b = read_pfm(p)
    assert b.shape == (7, 5) and np.array_equal(a, b)
    c = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)  # independent reader: rows bottom-up in the file
    assert np.array_equal(c, a)


def test_pfm_rejects_garbage(tmp_path):
    p = tmp_path / "x.pfm"
    p.write_bytes(b"P6\n1 1\n255\n\x00\x00\x00")
    with pytest.raises(VoxwalkError, match="not a PFM file"):
        read_pfm(p)
    p.write_bytes(b"Pf\n4 4\n-1.0\n" + b"\x00" * 8)
    with pytest.raises(VoxwalkError, match="truncated PFM"):
        read_pfm(p)


def test_atomic_write_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert not target.exists() and list(tmp_path.iterdir()) == []
    atomic_write_json(target, {"a": np.float32(1.5), "b": np.arange(3)})
    assert target.read_text().count("1.5") == 1
