"""Fig. 13 along the path: the cuts across the path measure the corridor's width and the beam's
height on a synthetic free-height map, also when the path turns; steps map to their arc length."""

import io
import math

import numpy as np
import pytest

from voxwalk.formats.plan import Pose2D, Step
from voxwalk.planning.path_profile import cut_profile, path_fig13, resample_path, step_arc_length

RES = 0.05


def _corridor_map():
    """4 x 4 m at 5 cm (centres 0..4 x -2..2): a corridor along x for x < 2 with walls beyond
    |y| = 0.40 (free cells -0.40..0.40: 17 cells, 0.85 m), a beam 1.2 m high at x 1.0..1.2, open
    beyond x = 2."""
    xs = np.round(np.arange(0, 4 + 1e-9, RES), 6)
    ys = np.round(np.arange(-2, 2 + 1e-9, RES), 6)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    fh = np.full(X.shape, 2.0)
    fh[(X < 2.0) & (np.abs(Y) > 0.41)] = 0.0
    fh[(X >= 1.0 - 1e-9) & (X <= 1.2 + 1e-9)] = np.minimum(fh[(X >= 1.0 - 1e-9) & (X <= 1.2 + 1e-9)], 1.2)
    return fh, (0.0, 4.0, -2.0, 2.0)


def test_cuts_measure_corridor_width_and_beam_height():
    fh, ext = _corridor_map()
    s, poses = resample_path(np.array([[0.2, 0.0, 0.0], [3.0, 0.0, 0.0]]), RES)
    assert s[0] == 0 and abs(s[-1] - 2.8) < 1e-9 and np.allclose(np.diff(s), RES)
    H = np.full(len(s), 1.0)
    free_h, width = cut_profile(fh, ext, poses, H, 0.2, RES)
    x = poses[:, 0]
    inside = (x > 0.3) & (x < 0.9)
    assert np.allclose(width[inside], 0.85) and np.allclose(free_h[inside], 2.0)
    beam = (x > 1.02) & (x < 1.18)
    assert np.allclose(free_h[beam], 1.2)
    assert np.all(np.isnan(width[x > 2.1]))  # open on both sides within the cut
    # a robot taller than the beam has no width there
    _, w_tall = cut_profile(fh, ext, poses, np.full(len(s), 1.4), 0.2, RES)
    assert np.all(w_tall[beam] == 0.0) and np.allclose(w_tall[inside], 0.85)


def test_cut_follows_the_heading():
    fh, ext = _corridor_map()
    # the same map transposed: the corridor runs along y; a path along +y (yaw pi/2)
    fhT, extT = fh.T.copy(), (ext[2], ext[3], ext[0], ext[1])
    s, poses = resample_path(np.array([[0.0, 0.2, math.pi / 2], [0.0, 0.9, math.pi / 2]]), RES)
    free_h, width = cut_profile(fhT, extT, poses, np.full(len(s), 1.0), 0.2, RES)
    assert np.allclose(width[1:-1], 0.85) and np.allclose(free_h[1:-1], 2.0)
    # the same points with heading +x cut along the corridor instead of across it: no wall met
    wrong = poses.copy()
    wrong[:, 2] = 0.0
    _, w_wrong = cut_profile(fhT, extT, wrong, np.full(len(s), 1.0), 0.2, RES)
    assert np.all(np.isnan(w_wrong[1:-1]))


def test_shapes_are_checked():
    fh, ext = _corridor_map()
    with pytest.raises(ValueError, match="robot_height_m"):
        cut_profile(fh, ext, np.zeros((3, 3)), np.ones(2), 0.2, RES)
    with pytest.raises(ValueError, match="free_height_m"):
        cut_profile(np.zeros(4), ext, np.zeros((1, 3)), np.ones(1), 0.2, RES)
    with pytest.raises(ValueError, match="path"):
        resample_path(np.zeros((0, 3)), RES)


def _steps_along_x(xs, heights):
    out = []
    for k, (x, h) in enumerate(zip(xs, heights)):
        side = "left" if k % 2 == 0 else "right"
        out.append(Step(k, side, Pose2D(x, 0.09 if side == "left" else -0.09, 0.0), 0.8, 0.2, 0.8,
                        robot_height_m=h, robot_width_m=0.6))
    return out


def test_steps_and_png_along_a_turning_path():
    fh, ext = _corridor_map()
    path = np.array([[0.2, 0.0, 0.0], [2.5, 0.0, 0.0], [2.5, 0.0, math.pi / 2], [2.5, 1.0, math.pi / 2]])
    s, poses = resample_path(path, RES)
    assert abs(s[-1] - 3.3) < 1e-9
    steps = _steps_along_x([0.5, 0.8, 1.1, 1.4], [1.45, 1.45, 1.1, 1.1])
    ks = step_arc_length(steps, s, poses)
    # feet centres: first step's foot, then the midpoints (0.65, 0.95, 1.25) -> arc length x - 0.2
    assert np.allclose(ks, [0.3, 0.45, 0.75, 1.05], atol=RES / 2 + 1e-9) and np.all(np.diff(ks) >= 0)
    png, prof = path_fig13(fh, ext, path, steps, 1.45, 0.5, RES)
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png), format="png")
    assert img.shape[0] > 300 and img.shape[1] > 600
    assert prof["s_m"].shape == prof["free_width_m"].shape == prof["free_height_m"].shape
    # before the turn the cuts cross the corridor; after it (heading +y at x = 2.5) they run along
    # x: the wall region x < 2 bounds them on the left, the open side (to x = 4) leaves them unbounded
    x, y = poses[:, 0], poses[:, 1]
    assert np.allclose(prof["free_width_m"][(x > 0.3) & (x < 0.9) & (y == 0)], 0.85)
    assert np.all(np.isnan(prof["free_width_m"][y > 0.6]))
    assert np.allclose(prof["free_height_m"][(x > 1.02) & (x < 1.18)], 1.2)
