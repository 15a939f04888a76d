"""Rigid transforms and the pinhole camera.

Conventions (used everywhere in voxwalk):

* World frame: x forward along the walking axis, y to the left, z up; metres.
* Camera frame: OpenCV's, x right, y down, z along the optical axis.
* Transforms are 4x4 float64 matrices named ``a_from_b``: ``p_a = a_from_b @ p_b``, so
  compositions read right to left (``world_from_cam = world_from_rig @ rig_from_cam``).
* Pixels: (u, v) = (column, row), the centre of the top-left pixel is (0, 0).

The paper's eq. (3)-(4) write the same projection in a camera frame whose x is up and y right:
``col = y f / z + c_col`` and ``row = -x f / z + c_row``. With OpenCV axes that is
``u = f x / z + cx`` and ``v = f y / z + cy`` (:func:`project`).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import VoxwalkError

GRAVITY_M_S2 = 9.81  # standard gravity, along world -z [m/s^2]


def _check_shape(name: str, a: np.ndarray, shape: tuple) -> None:
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise VoxwalkError(f"{name}: expected shape {want}, got {a.shape}")


def make_transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 transform from a 3x3 rotation and a 3-vector translation."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(rotation, dtype=np.float64)
    T[:3, 3] = np.asarray(translation, dtype=np.float64)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    T = np.asarray(T, dtype=np.float64)
    _check_shape("transform", T, (4, 4))
    R, t = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -R.T @ t)


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to (N, 3) points."""
    points = np.asarray(points, dtype=np.float64)
    _check_shape("points", points, (None, 3))
    return points @ T[:3, :3].T + T[:3, 3]


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


# Rotation taking OpenCV camera axes to a "body" frame looking along +x with z up:
# cam x (right) -> body -y, cam y (down) -> body -z, cam z (forward) -> body +x.
BODY_FROM_CAM_ROT = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def camera_pose(position_m: np.ndarray, yaw_rad: float = 0.0, pitch_down_rad: float = 0.0,
                roll_rad: float = 0.0) -> np.ndarray:
    """``world_from_cam`` of a camera at ``position_m`` looking along heading ``yaw_rad``
    (0 = +x), tilted down by ``pitch_down_rad`` (positive looks at the floor)."""
    R = rot_z(yaw_rad) @ rot_y(pitch_down_rad) @ rot_x(roll_rad) @ BODY_FROM_CAM_ROT
    return make_transform(R, position_m)


def look_at(eye_m: np.ndarray, target_m: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``world_from_cam`` of a camera at ``eye_m`` whose optical axis points at ``target_m``."""
    eye = np.asarray(eye_m, dtype=np.float64)
    z = np.asarray(target_m, dtype=np.float64) - eye
    n = np.linalg.norm(z)
    if n < 1e-12:
        raise VoxwalkError("look_at: eye and target coincide")
    z /= n
    up = np.asarray(up, dtype=np.float64)
    x = np.cross(z, up)  # right = forward x up ... (cam y is down)
    if np.linalg.norm(x) < 1e-9:
        raise VoxwalkError("look_at: viewing direction parallel to up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_transform(np.stack([x, y, z], axis=1), eye)


def focal_from_vfov(height_px: int, vfov_rad: float) -> float:
    """Focal length [px] of a pinhole with vertical field of view ``vfov_rad``."""
    return (height_px / 2.0) / math.tan(vfov_rad / 2.0)


def intrinsics(width_px: int, height_px: int, vfov_rad: float) -> np.ndarray:
    """3x3 K of an ideal camera with square pixels and the principal point at the image centre
    (pixel-centre convention: cx = (W - 1) / 2)."""
    f = focal_from_vfov(height_px, vfov_rad)
    return np.array([[f, 0.0, (width_px - 1) / 2.0], [0.0, f, (height_px - 1) / 2.0], [0.0, 0.0, 1.0]])


def project(K: np.ndarray, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (3)-(4): (N, 3) camera-frame points -> (N, 2) pixels (u, v) and depth z (N,)."""
    p = np.asarray(points_cam, dtype=np.float64)
    _check_shape("points_cam", p, (None, 3))
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * p[:, 0] / z + K[0, 2]
        v = K[1, 1] * p[:, 1] / z + K[1, 2]
    return np.stack([u, v], axis=1), z


def backproject(K: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
    """(H, W) z-depth [m] -> (H, W, 3) camera-frame points (non-finite depth gives NaN)."""
    depth = np.asarray(depth_m, dtype=np.float64)
    _check_shape("depth_m", depth, (None, None))
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    z = np.where(np.isfinite(depth), depth, np.nan)
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    return np.stack([x, y, z], axis=-1)


def view_pitch_rad(robot_height_m: float, camera_height_m: float, vfov_rad: float) -> tuple[float, float]:
    """View-direction control, eq. (8)-(10).

    Returns ``(q_n, D)``: the neck pitch ``q_n = theta_l - theta/2`` [rad], positive = looking
    down (theta_l is the angle of the lower edge of the view below the horizon), and the
    distance ``D`` [m] at which the view spans the floor up to ``robot_height_m``. Paper's
    numbers: H = 1.5 m, theta = 25.4 deg, H_c = 1.2 m give D = 3.27 m and q_n = 7.46 deg.
    """
    H, Hc, th = robot_height_m, camera_height_m, vfov_rad
    if not (0.0 < Hc < H):
        raise VoxwalkError(f"view_pitch_rad: need 0 < camera height ({Hc}) < robot height ({H})")
    t = math.tan(th)
    tan_l = (-H + math.sqrt(H * H + 4.0 * Hc * (H - Hc) * t * t)) / (2.0 * (H - Hc) * t)
    theta_l = math.atan(tan_l)
    D = Hc / tan_l
    return theta_l - th / 2.0, D
