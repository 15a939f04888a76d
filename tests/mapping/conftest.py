import numpy as np
import pytest

from voxwalk.geometry import camera_pose, intrinsics


@pytest.fixture
def small_cam():
    """A 64x48 camera at the origin, 1.0 m high, looking along +x (vfov 40 deg)."""
    W, H = 64, 48
    K = intrinsics(W, H, np.radians(40.0))
    T = camera_pose(np.array([0.0, 0.0, 1.0]), yaw_rad=0.0)
    return K, W, H, T


@pytest.fixture(scope="session", autouse=True)
def _taichi_cpu():
    from voxwalk.backend import ensure_taichi

    ensure_taichi()
