"""Where the head looks in the navigation loop: the neck angles that see the most of the voxels
the plan needs observed (through the real camera model), else the path ahead at the pitch of
eq. (8)-(10); before the first step, a fixed scan."""

from __future__ import annotations

import math

import numpy as np

from ..formats.plan import Plan
from ..mapping.grid import Label
from ..planning.search import wrap
from ..planning.view import neck_pitch_rad


def gaze(head_xyz: np.ndarray, heading_rad: float, target_xyz: np.ndarray, pitch_lim, yaw_lim) -> tuple[float, float]:
    """(neck pitch down, neck yaw left) [rad] that aim the optical axis from ``head_xyz`` at
    ``target_xyz`` for a torso facing ``heading_rad``, clipped to the limits."""
    d = np.asarray(target_xyz, float) - np.asarray(head_xyz, float)
    yaw = wrap(math.atan2(d[1], d[0]) - heading_rad)
    pitch = math.atan2(-d[2], max(math.hypot(d[0], d[1]), 1e-6))
    return float(np.clip(pitch, *pitch_lim)), float(np.clip(yaw, *yaw_lim))


GAZE_PITCH_STEPS = 6   # candidate neck pitches between the limits
GAZE_YAW_STEPS = 9     # candidate neck yaws between the limits
GAZE_BAND_FACTOR = 1.1  # a target counts as seeable from this factor of band_min_m on


def surface_too_near(gm, cam_xyz: np.ndarray, pts: np.ndarray, min_range_m: float) -> np.ndarray:
    """(N,) bool: whether the ray from ``cam_xyz`` through each of ``pts`` (N, 3) meets a voxel of
    ``gm`` observed occupied between the point and ``min_range_m`` from the camera: the surface the
    ray would measure is nearer than the sensor measures, so the point is not observed through it
    (sampled every voxel along the ray)."""
    spec = gm.spec
    d = pts - cam_xyz[None, :]
    dist = np.linalg.norm(d, axis=1)
    u = d / np.maximum(dist, 1e-9)[:, None]
    s = np.arange(0.0, max(min_range_m, 0.0) + spec.resolution_m, spec.resolution_m)
    r = dist[:, None] + spec.resolution_m + s[None, :]          # beyond the point
    inside = r <= min_range_m
    idx = spec.index_of((cam_xyz[None, None, :] + u[:, None, :] * r[..., None]).reshape(-1, 3))
    ok = spec.in_bounds(idx) & inside.reshape(-1)
    occ = np.zeros(len(idx), bool)
    i, j, k = idx[ok].T
    lab, o = gm.labels[i, j, k], gm.cnt_occupied[i, j, k].astype(np.float32)
    n = o + gm.cnt_vacant[i, j, k]
    occ[ok] = (lab == int(Label.OCCUPIED)) | ((lab == int(Label.OBSERVED)) & (o > 0) & (o >= gm.p_thd * n))
    return occ.reshape(r.shape).any(axis=1)


class Gaze:
    """Where the next view looks (see the module docstring)."""

    def __init__(self, nav_cfg, env, pm, robot, min_range_m: float | None = None):
        self.cfg, self.env, self.pm = nav_cfg, env, pm
        # the nearest depth a view measures: the band's near end, or the stereo matcher's nearest
        # depth (its largest disparity) when that is farther
        self.min_range_m = max(float(nav_cfg.band_min_m), float(min_range_m or 0.0))
        #: the map the loop planned on last (GridMap; None: not known): a target whose ray meets an
        #: occupied voxel nearer than min_range_m cannot be observed (its surface is not measured)
        self.grid = None
        self.neck_q = pm.robot.idx_q(robot.joints.neck_pitch)
        self.yaw_q = pm.robot.idx_q(robot.joints.neck_yaw)
        m = 0.02
        self.pitch_lim = (pm.lo[self.neck_q] + m, pm.hi[self.neck_q] - m)
        self.yaw_lim = (pm.lo[self.yaw_q] + m, pm.hi[self.yaw_q] - m)

    def best_view(self, cam_pose, pts: np.ndarray):
        """(pitch, yaw, weight, count): of candidate neck angles, the one whose left camera
        (``cam_pose(pitch, yaw)`` -> world_from_cam, from the robot's kinematics) sees the largest
        weight of ``pts`` ([x, y, z, weight] rows) inside the image and the depth band (from
        ``GAZE_BAND_FACTOR`` x the band's near end: a voxel nearer than the sensor measures is still
        crossed by rays to farther surfaces), leaving out those whose ray meets a surface of
        :attr:`grid` nearer than :attr:`min_range_m`; None if none sees any."""
        cam = self.pm.cfg.rig.camera
        K = cam.K
        w = pts[:, 3] if pts.shape[1] > 3 else np.ones(len(pts))
        if self.grid is not None and self.min_range_m > self.cfg.band_min_m:
            w = np.where(surface_too_near(self.grid, cam_pose(0.0, 0.0)[:3, 3], pts[:, :3], self.min_range_m), 0.0, w)
        P = np.c_[pts[:, :3], np.ones(len(pts))]
        best = None
        for p in np.linspace(*self.pitch_lim, GAZE_PITCH_STEPS):
            for y in np.linspace(*self.yaw_lim, GAZE_YAW_STEPS):
                pc = (np.linalg.inv(cam_pose(float(p), float(y))) @ P.T)[:3]
                z = pc[2]
                with np.errstate(divide="ignore", invalid="ignore"):
                    u = K[0, 0] * pc[0] / z + K[0, 2]
                    v = K[1, 1] * pc[1] / z + K[1, 2]
                seen = (w > 0) & ((z >= GAZE_BAND_FACTOR * self.cfg.band_min_m) & (z <= self.cfg.band_max_m) & (u >= 0)
                        & (u < cam.width_px) & (v >= 0) & (v < cam.height_px))
                n = float(w[seen].sum())
                if n > 0 and (best is None or n > best[2] + 1e-9 or (abs(n - best[2]) <= 1e-9 and abs(y) < abs(best[1]))):
                    best = (float(p), float(y), n, int(seen.sum()))
        return best

    def angles(self, view: int, q: np.ndarray, world_from_head: np.ndarray, heading: float, waist_m: float,
               last_plan: Plan | None, cam_pose) -> tuple[float, float, str]:
        init = self.cfg.initial_gaze_deg
        if view < len(init):
            p, y = (math.radians(v) for v in init[view])
            return float(np.clip(p, *self.pitch_lim)), float(np.clip(y, *self.yaw_lim)), "initial scan"
        head = world_from_head[:3, 3]
        targets = [] if last_plan is None else last_plan.extra.get("view_targets_m") or []
        if targets:
            best = self.best_view(cam_pose, np.asarray(targets, float))
            if best is not None:
                return best[0], best[1], f"unobserved space ({best[3]} of {len(targets)} points in view)"
        qn, D = neck_pitch_rad(self.env.standard_height_m, self.env.camera_height_at(waist_m), self.env.vfov_rad,
                               self.pitch_lim)
        D = self.cfg.gaze_distance_m or (D if math.isfinite(D) else 3.0)
        path = [] if last_plan is None else last_plan.extra.get("path") or []
        yaw = 0.0
        if len(path) > 1:
            P = np.asarray(path, float)
            d = np.hypot(P[:, 0] - head[0], P[:, 1] - head[1])
            k = int(np.argmin(np.abs(d - D)))
            yaw = float(np.clip(wrap(math.atan2(P[k, 1] - head[1], P[k, 0] - head[0]) - heading), *self.yaw_lim))
        return float(qn), yaw, "path ahead (eq. 8-10)"
