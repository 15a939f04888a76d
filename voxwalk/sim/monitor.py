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


class ContactAccumulator:
    """Contacts of ``robot`` with the floor bodies and named scene bodies, accumulated over the
    physics steps of one control tick: forces are averaged (a force sensor sampled at the
    control rate), so the centre of pressure is the impulse-weighted mean over the tick rather
    than one solver iteration's split of the contact impulses."""

    def __init__(self, cid: int, robot: int, link_names: dict[int, str], foot_links: dict[str, int],
                 floor_ids: set[int], scene_names: dict[int, str]):
        self.cid, self.robot, self.link_names = cid, robot, link_names
        self.foot_links, self.floor_ids, self.scene_names = foot_links, set(floor_ids), scene_names
        self.side_of = {v: k for k, v in foot_links.items()}
        self.reset()

    def reset(self) -> None:
        self.n = 0
        self.f_sum, self.p_sum = 0.0, np.zeros(2)
        self.foot_force = {side: 0.0 for side in self.foot_links}
        self.foot_moment = {side: np.zeros(2) for side in self.foot_links}
        self.others: set[str] = set()
        self.scene: set[tuple[str, str]] = set()

    def add(self) -> None:
        """Read the contacts after one physics step."""
        self.n += 1
        for c in pb.getContactPoints(bodyA=self.robot, physicsClientId=self.cid):
            other, link, fn = c[2], c[3], c[9]
            if other == self.robot:
                continue
            if other in self.floor_ids:
                if fn <= 0:
                    continue
                pos = np.array(c[5][:2])  # on the robot
                self.f_sum += fn
                self.p_sum += fn * pos
                side = self.side_of.get(link)
                if side is not None:
                    self.foot_force[side] += fn
                    self.foot_moment[side] += fn * pos
                else:
                    self.others.add(self.link_names.get(link, str(link)))
            else:
                self.scene.add((self.link_names.get(link, str(link)), self.scene_names.get(other, str(other))))

    def state(self) -> ContactState:
        """The averaged contact state of the tick (then start a new tick with ``reset``)."""
        n = max(self.n, 1)
        zmp = self.p_sum / self.f_sum if self.f_sum > 1e-6 else None
        cops = {s: (self.foot_moment[s] / self.foot_force[s] if self.foot_force[s] > 1e-6 else None)
                for s in self.foot_links}
        force = {s: f / n for s, f in self.foot_force.items()}
        return ContactState(zmp, force, cops, sorted(self.others), sorted(self.scene))


def read_contacts(cid: int, robot: int, link_names: dict[int, str], foot_links: dict[str, int],
                  floor_ids: set[int], scene_names: dict[int, str]) -> ContactState:
    """Contacts after the last physics step only."""
    acc = ContactAccumulator(cid, robot, link_names, foot_links, floor_ids, scene_names)
    acc.add()
    return acc.state()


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
