"""The vacancy fill (MapConfig.vacancy_fill_px): pixels without range clear the voxels in front of
their neighbours' ranges. Kernel against the NumPy reference, and against the scene's geometry."""

import numpy as np
import pytest

from voxwalk.geometry import intrinsics, look_at
from voxwalk.mapping import reference as R
from voxwalk.mapping.config import MapConfig
from voxwalk.mapping.grid import GridSpec, Label
from voxwalk.mapping.kernels import MapAccumulator, vacancy_depth_fast
from voxwalk.mapping.synthetic import SimpleBox, render_depth


def _cfg(spec, **kw):
    return MapConfig(bounds_min_m=spec.origin_m, bounds_max_m=tuple(spec.bounds_max_m),
                     resolution_m=spec.resolution_m, render=False, **kw)


@pytest.mark.parametrize("r", [1, 2, 3])
def test_vacancy_depth_fast_equals_reference_seeded(r):
    rng = np.random.default_rng(r)
    d = rng.uniform(0.5, 5.0, (37, 53)).astype(np.float32)
    d[rng.random(d.shape) < 0.4] = np.inf
    d[:, :4] = np.inf  # a border strip without range: no neighbour within r of its first columns
    want = R.vacancy_depth(d, r)
    np.testing.assert_array_equal(vacancy_depth_fast(d, r), want)
    assert np.all(want[:, :4 - r] == 0.0)  # nothing to clear from
    i, j = 20, 30
    win = d[i - r:i + r + 1, j - r:j + r + 1]
    assert want[i, j] == (win[np.isfinite(win)].min() if np.isfinite(win).any() else 0.0)


def _views(rng, n):
    boxes = [SimpleBox((2.5, 0.0, 0.4), (0.5, 0.6, 0.8))]
    out = []
    for _ in range(n):
        eye = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.4, 0.4), rng.uniform(1.2, 1.6)])
        out.append(look_at(eye, np.array([2.0, rng.uniform(-0.3, 0.3), 0.0])))
    return boxes, out


def test_fill_kernel_matches_reference_seeded():
    rng = np.random.default_rng(3)
    W, H = 80, 60
    K = intrinsics(W, H, np.radians(50.0))
    spec = GridSpec.from_bounds((0.5, -1.0, -0.1), (3.9, 1.0, 1.3), 0.05)
    acc = MapAccumulator(spec, _cfg(spec, vacancy_fill_px=2))
    boxes, poses = _views(rng, 3)
    cleared = 0
    for T in poses:
        d = render_depth(K, W, H, T, boxes)
        d[rng.random(d.shape) < 0.15] = np.inf
        ref = R.view_labels(spec, d, K, T, vacancy_fill_px=2)
        paper = R.view_labels(spec, d, K, T)
        got = acc.label_view(d, K, T)
        # float32 camera coordinates in the kernel: ties at a comparison's boundary may differ
        assert np.count_nonzero(got != ref) <= 1e-4 * spec.num_voxels
        changed = ref != paper
        assert np.all(paper[changed] == Label.UNKNOWN) and np.all(ref[changed] == Label.VACANT)
        cleared += int(changed.sum())
    assert cleared > 100


def test_fill_clears_the_air_over_a_floor_with_removed_lines_and_never_a_surface():
    """A floor and a box seen with every 6th column removed (1 px lines, as the competitive filter
    leaves on a slanted floor). Against the labels of the complete depth image (the truth): the
    paper's rule leaves the voxels on those columns unknown; the fill clears nearly all of them
    and never a voxel the complete image does not show vacant (a surface, inside or behind the box)."""
    W, H = 120, 90
    K = intrinsics(W, H, np.radians(50.0))
    spec = GridSpec.from_bounds((0.6, -0.8, 0.02), (3.4, 0.8, 1.2), 0.04)
    box = SimpleBox((2.4, 0.0, 0.3), (0.4, 0.5, 0.6))
    T = look_at(np.array([0.0, 0.0, 1.4]), np.array([2.0, 0.0, 0.0]))
    full = render_depth(K, W, H, T, [box])
    d = full.copy()
    d[:, ::6] = np.inf
    truth = R.view_labels(spec, full, K, T)
    paper = R.view_labels(spec, d, K, T)
    fill = R.view_labels(spec, d, K, T, vacancy_fill_px=2)
    lost = (paper == Label.UNKNOWN) & (truth == Label.VACANT)
    assert lost.sum() > 200
    # (the rest: voxels within a voxel of the nearest floor range among their neighbours' rows)
    assert np.count_nonzero((fill == Label.VACANT) & lost) >= 0.9 * lost.sum()
    assert not np.any((fill == Label.VACANT) & (truth != Label.VACANT))
    c = spec.centers()
    inside = np.all(np.abs(c - np.asarray(box.center_m)) <= np.asarray(box.size_m) / 2 - spec.resolution_m, axis=-1)
    assert inside.sum() > 100 and not np.any(fill[inside] == Label.VACANT)
    acc = MapAccumulator(spec, _cfg(spec, vacancy_fill_px=2))
    assert np.count_nonzero(acc.label_view(d, K, T) != fill) <= 1e-4 * spec.num_voxels


def test_vacancy_fill_px_config_checked():
    from voxwalk.config import FieldError

    from voxwalk.online.nav_config import NavRunConfig

    for bad in (-1, 17, 1.5, True):
        with pytest.raises(FieldError, match="vacancy_fill_px"):
            MapConfig(vacancy_fill_px=bad)
        with pytest.raises(FieldError, match="vacancy_fill_px"):
            NavRunConfig(vacancy_fill_px=bad)
