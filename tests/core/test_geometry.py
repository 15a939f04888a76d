import math

import numpy as np

from voxwalk.geometry import (backproject, camera_pose, intrinsics, invert, look_at, project, transform_points,
                              view_pitch_rad)


def test_project_backproject_roundtrip():
    K = intrinsics(616, 472, math.radians(25.4))
    assert abs(K[0, 0] - 1047.2) < 0.1  # f = (H/2) / tan(vfov/2)
    rng = np.random.default_rng(1)
    depth = rng.uniform(1, 5, (472, 616))
    P = backproject(K, depth).reshape(-1, 3)
    uv, z = project(K, P)
    u, v = np.meshgrid(np.arange(616), np.arange(472))
    assert np.allclose(uv[:, 0], u.ravel()) and np.allclose(uv[:, 1], v.ravel()) and np.allclose(z, depth.ravel())


def test_transforms():
    T = camera_pose([1, 2, 1.5], yaw_rad=0.3, pitch_down_rad=0.2)
    p = np.random.default_rng(2).normal(size=(10, 3))
    assert np.allclose(transform_points(invert(T), transform_points(T, p)), p)
    # optical axis of a camera looking at a target passes through it
    L = look_at([0, 0, 1], [3, 1, 0.5])
    tgt_cam = transform_points(invert(L), np.array([[3, 1, 0.5]]))[0]
    assert abs(tgt_cam[0]) < 1e-9 and abs(tgt_cam[1]) < 1e-9 and tgt_cam[2] > 0
    # camera_pose with zero pitch looks along +x, image down = world down
    C = camera_pose([0, 0, 0])
    assert np.allclose(C[:3, 2], [1, 0, 0]) and np.allclose(C[:3, 1], [0, 0, -1])


def test_view_direction_paper_numbers():
    q_n, D = view_pitch_rad(1.5, 1.2, math.radians(25.4))
    assert abs(D - 3.27) < 0.01
    assert abs(math.degrees(q_n) - 7.5) < 0.1
    # eq. (8) holds: the lower edge hits the floor at D and the upper edge passes H at D
    th_l = q_n + math.radians(25.4) / 2
    assert abs(math.tan(th_l) - 1.2 / D) < 1e-9
    assert abs(math.tan(math.radians(25.4) - th_l) - 0.3 / D) < 1e-9
