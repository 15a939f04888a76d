"""The top-view plot: a PNG of the expected size from a tiny synthetic input, footsteps drawn."""

import io
import math

import numpy as np
import pytest

from voxwalk.formats.plan import Pose2D, Step
from voxwalk.planning.topview import DPI, figure_layout, height_band, scene_free_height, topview_png
from voxwalk.scene import Box, Floor, Gate, Opening, SceneConfig


def _decode(png: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(io.BytesIO(png), format="png")


def _steps():
    return [
        Step(0, "left", Pose2D(0.3, 0.09, 0.0), 0.8, 0.2, 1.00),
        Step(1, "right", Pose2D(0.6, -0.09, 0.2), 0.8, 0.2, 0.85, torso_yaw_rad=0.3),
        Step(2, "left", Pose2D(0.9, 0.12, 0.4), 0.8, 0.2, 0.75, torso_yaw_rad=0.4, arms="folded"),
    ]


SCENE = SceneConfig(
    name="tiny", floor=Floor(center_m=(1.0, 0.0), size_m=(2.0, 1.0)),
    gates=(Gate(distance_m=1.5, width_m=0.8, height_m=1.6, opening=Opening(width_m=0.4, height_m=1.2)),),
    boxes=(Box(center_m=(0.5, -0.3, 0.15), size_m=(0.2, 0.2, 0.3), yaw_rad=0.4),))


def test_png_decodes_with_the_layout_size():
    fh = np.full((21, 11), np.inf)  # 2 x 1 m at 0.1 m: cell centres 0..2 x -0.5..0.5
    fh[15, :] = 0.0
    fh[5:8, 2:5] = 1.2
    fh[0, 0] = np.nan
    extent = (0.0, 2.0, -0.5, 0.5)
    png = topview_png(fh, extent, _steps(), scene=SCENE, path_xy_m=[(0, 0), (0.45, 0.0), (0.75, 0.0)],
                      goal_xy_m=(1.8, 0.0), blocked_kind="no_path", title="tiny")
    img = _decode(png)
    w_in, h_in = figure_layout((-0.05, 2.05, -0.55, 0.55))["size_in"]
    assert img.shape[:2] == (round(h_in * DPI), round(w_in * DPI))
    assert img.shape[2] in (3, 4)
    assert float(img[..., :3].std()) > 0.05  # not a blank canvas


def test_footsteps_and_obstacles_change_the_picture():
    fh = np.full((21, 11), np.inf)
    extent = (0.0, 2.0, -0.5, 0.5)
    bare = _decode(topview_png(fh, extent, []))
    drawn = _decode(topview_png(fh, extent, _steps(), scene=SCENE, goal_xy_m=(1.8, 0.0)))
    assert bare.shape == drawn.shape
    assert np.mean(np.any(np.abs(bare - drawn) > 0.1, axis=-1)) > 0.002


def test_scene_free_height_and_bands():
    fh = scene_free_height(SCENE, (0.0, 2.0, -0.5, 0.5), 0.05)
    assert fh.shape == (41, 21)
    assert fh[30, 10] == pytest.approx(1.2)  # x = 1.5, y = 0: under the board above the opening
    assert fh[30, 3] == 0.0 and fh[30, 0] == math.inf  # the board beside the opening (y = -0.35); beside the board
    assert fh[10, 4] == 0.0  # the rotated box at (0.5, -0.3)
    assert height_band(1.2, 1.6) == "overhead" and height_band(0.0, 0.3) == "low" and height_band(0.0, 1.6) == "full"


def test_bad_free_height_shape():
    with pytest.raises(ValueError, match="free_height_m"):
        topview_png(np.zeros(5), (0, 1, 0, 1), [])
