"""View-direction control (paper IV-B, eq. 8-10): the neck pitch that makes the lower edge of the
view meet the floor at the distance D where the upper edge reaches the robot's standard height."""

from __future__ import annotations

import math

from ..errors import VoxwalkError
from ..geometry import view_pitch_rad


def neck_pitch_rad(standard_height_m: float, camera_height_m: float, vfov_rad: float,
                   limits_rad: tuple[float, float] | None = None) -> tuple[float, float]:
    """``(q_n, D)``: neck pitch [rad] (positive = looking down) and the distance D [m] (eq. 8-10)
    for the current camera height; clipped to ``limits_rad`` when given. A camera at or above the
    standard height (cannot happen in a walking posture) looks level, D = inf."""
    if not vfov_rad > 0 or not vfov_rad < math.pi:
        raise VoxwalkError(f"vfov_rad: expected a field of view in (0, pi), got {vfov_rad}")
    if camera_height_m <= 0:
        raise VoxwalkError(f"camera height: expected a positive height, got {camera_height_m}")
    if camera_height_m >= standard_height_m:
        q, d = 0.0, math.inf
    else:
        q, d = view_pitch_rad(standard_height_m, camera_height_m, vfov_rad)
    if limits_rad is not None:
        q = min(max(q, limits_rad[0]), limits_rad[1])
    return q, d


GAZE_LIMIT_MARGIN_RAD = 0.02  # the gaze keeps the neck this far inside its joint limits


def nearest_floor_seen_m(pm, waist_height_m: float) -> float:
    """The cameras' blind radius [m]: the horizontal distance from the feet centre to the nearest
    floor point the left camera's image can show with the neck pitched down as far as it goes
    (less ``GAZE_LIMIT_MARGIN_RAD``), at ``waist_height_m`` with the standard upper body; the
    floor nearer than this cannot be observed from where the robot stands. ``pm`` is the robot's
    :class:`~voxwalk.robot.posture.PostureModel`."""
    import numpy as np

    from ..robot.posture import Posture

    robot = pm.cfg
    q, _ = pm.pose(Posture(waist_height_m))
    iq = pm.robot.idx_q(robot.joints.neck_pitch)
    q[iq] = pm.hi[iq] - GAZE_LIMIT_MARGIN_RAD
    q[pm.robot.idx_q(robot.joints.neck_yaw)] = 0.0
    cam = robot.rig.camera
    T = pm.robot.world_from_rig(q) @ robot.rig.rig_from_cam("left")
    u = np.arange(cam.width_px, dtype=float) + 0.5
    rays = np.linalg.inv(cam.K) @ np.stack([u, np.full_like(u, cam.height_px - 0.5), np.ones_like(u)])
    d = T[:3, :3] @ rays                      # (3, W) world directions of the image's bottom row
    down = d[2] < -1e-9
    if not down.any():
        return math.inf
    t = -T[2, 3] / d[2, down]
    x, y = T[0, 3] + t * d[0, down], T[1, 3] + t * d[1, down]
    return float(np.hypot(x, y).min())
