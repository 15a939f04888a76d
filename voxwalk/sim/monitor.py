"""What happens to a walking robot in PyBullet: measured ZMP (centre of pressure of the floor
contacts), the support polygon, contacts with the scene, smallest clearance, and falls."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb


@dataclass
class ContactState:
    zmp_m: np.ndarray | None     # (2,) centre of pressure of all floor contacts; None when airborne
    foot_force_n: dict[str, float]  # 'left'/'right' -> normal force [N] from the floor
    foot_cop_m: dict[str, np.ndarray | None]  # 'left'/'right' -> centre of pressure (2,) of that foot
    other_floor_links: list[str]    # robot links other than the feet touching the floor
    scene_contacts: list[tuple[str, str]]  # (robot link, scene body) pairs in contact


def read_contacts(cid: int, robot: int, link_names: dict[int, str], foot_links: dict[str, int],
                  floor_ids: set[int], scene_names: dict[int, str]) -> ContactState:
    """Contacts of ``robot`` with the floor bodies and the named scene bodies."""
    f_sum, p_sum = 0.0, np.zeros(2)
    foot_force = {side: 0.0 for side in foot_links}
    foot_moment = {side: np.zeros(2) for side in foot_links}
    side_of = {v: k for k, v in foot_links.items()}
    others: set[str] = set()
    scene: set[tuple[str, str]] = set()
    for c in pb.getContactPoints(bodyA=robot, physicsClientId=cid):
        other, link, fn = c[2], c[3], c[9]
        if other == robot:
            continue
        if other in floor_ids:
            if fn <= 0:
                continue
            pos = c[5]  # on the robot
            f_sum += fn
            p_sum += fn * np.array(pos[:2])
            if link in side_of:
                foot_force[side_of[link]] += fn
                foot_moment[side_of[link]] += fn * np.array(pos[:2])
            else:
                others.add(link_names.get(link, str(link)))
        else:
            scene.add((link_names.get(link, str(link)), scene_names.get(other, str(other))))
    zmp = p_sum / f_sum if f_sum > 1e-6 else None
    cops = {side: (foot_moment[side] / foot_force[side] if foot_force[side] > 1e-6 else None) for side in foot_links}
    return ContactState(zmp, foot_force, cops, sorted(others), sorted(scene))


def foot_rectangle(x_m: float, y_m: float, yaw_rad: float, length_m: float, width_m: float) -> np.ndarray:
    """(4, 2) corners of a sole rectangle centred on the sole frame, counter-clockwise."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    half = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [length_m / 2, width_m / 2]
    R = np.array([[c, -s], [s, c]])
    return half @ R.T + [x_m, y_m]


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain) of (n, 2) points."""
    pts = sorted(map(tuple, np.asarray(points, float)))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def signed_distance_inside(p: np.ndarray, hull: np.ndarray) -> float:
    """Distance [m] from ``p`` to the boundary of a CCW convex polygon: > 0 inside, < 0 outside."""
    d_min = math.inf
    n = len(hull)
    outside = False
    for i in range(n):
        a, b = hull[i], hull[(i + 1) % n]
        e = b - a
        L = math.hypot(e[0], e[1])
        d = (e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])) / L  # > 0 left of the edge (inside)
        outside |= d < 0
        d_min = min(d_min, d)
    if not outside:
        return d_min
    # outside: Euclidean distance to the polygon
    best = math.inf
    for i in range(n):
        a, b = hull[i], hull[(i + 1) % n]
        e = b - a
        t = min(max(np.dot(p - a, e) / np.dot(e, e), 0.0), 1.0)
        best = min(best, float(np.linalg.norm(p - (a + t * e))))
    return -best


def min_clearance(cid: int, robot: int, obstacle_ids: list[int], max_dist_m: float = 1.0) -> float:
    """Smallest distance [m] between the robot and any obstacle (inf when none within max_dist_m)."""
    best = math.inf
    for ob in obstacle_ids:
        for c in pb.getClosestPoints(robot, ob, max_dist_m, physicsClientId=cid):
            best = min(best, c[8])
    return best


@dataclass
class FallDetector:
    """Fallen when the waist drops below ``height_ratio`` of its planned height, the body tilts
    more than ``tilt_rad``, or a link other than the feet touches the floor."""

    height_ratio: float = 0.6
    tilt_rad: float = 0.7
    fell: bool = False
    time_s: float | None = None
    cause: str = ""
    events: list = field(default_factory=list)

    def update(self, t_s: float, waist_z_m: float, waist_z_ref_m: float, roll_rad: float, pitch_rad: float,
               other_floor_links: list[str]) -> bool:
        if self.fell:
            return True
        cause = ""
        if waist_z_m < self.height_ratio * waist_z_ref_m:
            cause = f"waist height {waist_z_m:.2f} m < {self.height_ratio:.0%} of the planned {waist_z_ref_m:.2f} m"
        elif max(abs(roll_rad), abs(pitch_rad)) > self.tilt_rad:
            cause = f"body tilt roll {roll_rad:.2f} / pitch {pitch_rad:.2f} rad beyond {self.tilt_rad} rad"
        elif other_floor_links:
            cause = f"{', '.join(other_floor_links)} touched the floor"
        if cause:
            self.fell, self.time_s, self.cause = True, t_s, cause
        return self.fell
