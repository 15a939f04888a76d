"""The rig conventions the matcher assumes, checked on frames rendered by `voxwalk capture`."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from voxwalk.formats.dataset import Dataset
from voxwalk.stereo.pipeline import rig_geometry

SAMPLE = Path(__file__).resolve().parents[2] / "datasets" / "sample_gates"


@pytest.mark.skipif(not (SAMPLE / "dataset.json").is_file(), reason="datasets/sample_gates not present")
def test_right_and_top_shifts_on_captured_frames():
    ds = Dataset(SAMPLE)
    rig = rig_geometry(ds)
    assert rig["baseline_m"] > 0 and rig["top_offset_m"] > 0
    z = ds.depth(0)
    left = ds.image(0, "left").astype(np.float32)
    ys, xs = np.mgrid[0:z.shape[0], 0:z.shape[1]].astype(np.float32)
    ok = np.isfinite(z)
    d = (rig["focal_px"] * rig["baseline_m"] / z).astype(np.float32)
    dv = (rig["focal_px"] * rig["top_offset_m"] / z).astype(np.float32)

    def err(img, mx, my):
        return float(np.abs(cv2.remap(img.astype(np.float32), mx, my, cv2.INTER_LINEAR) - left)[ok].mean())

    right, top = ds.image(0, "right"), ds.image(0, "top")
    # right(x - d, y) = left(x, y) and top(x, y + d_v) = left(x, y): the top camera sees points lower
    assert err(right, xs - d, ys) < 0.4 * err(right, xs + d, ys)
    assert err(top, xs, ys + dv) < 0.5 * err(top, xs, ys - dv)
