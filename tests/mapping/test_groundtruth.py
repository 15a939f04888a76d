"""Ground-truth voxelisation: boxes and floor counted by hand, the posed robot's meshes checked
against the robot model's size."""

import numpy as np
from voxwalk.evaluation.groundtruth import boxes_occupancy, floor_occupancy, mesh_occupancy, robot_meshes
from voxwalk.evaluation.map_eval import surface_voxels
from voxwalk.mapping.grid import GridSpec
from voxwalk.mapping.synthetic import SimpleBox
from voxwalk.scene import Floor, SceneConfig, load_scene


def test_axis_aligned_box_voxels_counted_by_hand():
    spec = GridSpec.from_bounds((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.1)
    # box x 0.22..0.58 (overlaps voxels centred 0.2..0.6: 5), y 0.30..0.50 exactly on voxel faces ->
    # centres 0.3, 0.4, 0.5 whose cubes overlap (0.25..0.55): 3; z 0.0..0.05 -> centres 0.0 and 0.1? 0.1's cube
    # starts at 0.05 = touching only, not overlapping: 1
    occ = boxes_occupancy(spec, [SimpleBox((0.40, 0.40, 0.025), (0.36, 0.20, 0.05))])
    assert occ.sum() == 5 * 3 * 1
    assert occ[2:7, 3:6, 0].all()


def test_box_outside_grid_and_floor():
    spec = GridSpec.from_bounds((0.0, 0.0, -0.1), (1.0, 1.0, 0.5), 0.05)
    assert boxes_occupancy(spec, [SimpleBox((5.0, 5.0, 5.0), (1.0, 1.0, 1.0))]).sum() == 0
    sc = SceneConfig(floor=Floor(center_m=(0.0, 0.0), size_m=(10.0, 10.0)))
    fl = floor_occupancy(spec, sc)
    z = spec.axis_centers(2)
    layers = np.nonzero(fl.any(axis=(0, 1)))[0]
    np.testing.assert_allclose(z[layers], [-0.1, -0.05, 0.0], atol=1e-9)  # the ground under z = 0
    surf = surface_voxels(fl)
    assert np.all(surf[:, :, 2]) and not surf[:, :, :2].any()  # only the top layer is a visible surface


def test_robot_meshes_match_the_model_size():
    sc = load_scene("around_robot")
    m = robot_meshes(sc)
    lo, hi = m.vertices.min(0), m.vertices.max(0)
    assert abs(lo[2]) < 0.01          # soles on the floor
    assert 1.6 < hi[2] < 1.8          # Talos standing: 1.69-1.76 m
    assert abs((lo[1] + hi[1]) / 2) < 0.05 and abs((lo[0] + hi[0]) / 2) < 0.1  # centred on the origin
    spec = GridSpec.from_bounds((-0.6, -0.6, 0.02), (0.6, 0.6, 1.82), 0.04)
    occ = mesh_occupancy(spec, m)
    i, j, k = spec.index_of(np.array([[0.0, 0.0, 1.1]]))[0]
    assert occ[i, j, k]               # the torso is solid
    i, j, k = spec.index_of(np.array([[0.55, 0.55, 0.5]]))[0]
    assert not occ[i, j, k]           # a corner of the grid is free
    i, j, k = spec.index_of(np.array([[0.0, 0.0, 0.36]]))[0]
    assert not occ[i, j, k]           # the gap between the knees is free
    assert 1000 < occ.sum() < 6000    # ~0.1-0.3 m^3 of robot at 4 cm
