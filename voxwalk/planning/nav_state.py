"""The navigation planner's state between two steps (:class:`NavState`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import VoxwalkError
from ..formats.plan import Pose2D
from .footsteps import foot_at, mid_pose
from .search import wrap


@dataclass(frozen=True)
class NavState:
    """The robot between two steps: both feet, the next swing foot, the waist height and the
    width level of the posture ladder (0 = standard)."""

    left: Pose2D
    right: Pose2D
    next_swing: str = "left"
    waist_height_m: float | None = None
    u_level: int = 0

    @classmethod
    def standing(cls, x_m: float, y_m: float, yaw_rad: float, spread_m: float, waist_height_m: float | None = None):
        p = (x_m, y_m, yaw_rad)
        return cls(foot_at(p, "left", spread_m), foot_at(p, "right", spread_m), "left", waist_height_m, 0)

    @property
    def body_pose(self) -> tuple[float, float, float]:
        return mid_pose(self.left, self.right)

    def feet_together(self, tol_m: float = 1e-4) -> bool:
        c, s = math.cos(self.left.yaw_rad), math.sin(self.left.yaw_rad)
        dx, dy = self.left.x_m - self.right.x_m, self.left.y_m - self.right.y_m
        return abs(c * dx + s * dy) < tol_m and abs(wrap(self.left.yaw_rad - self.right.yaw_rad)) < 1e-4

    def to_json(self) -> dict:
        return {"left": asdict(self.left), "right": asdict(self.right), "next_swing": self.next_swing,
                "waist_height_m": self.waist_height_m, "u_level": self.u_level}

    @classmethod
    def from_json(cls, d: dict) -> "NavState":
        try:
            return cls(Pose2D(**d["left"]), Pose2D(**d["right"]), str(d["next_swing"]),
                       None if d.get("waist_height_m") is None else float(d["waist_height_m"]), int(d["u_level"]))
        except (KeyError, TypeError, ValueError) as e:
            raise VoxwalkError(f"nav_state: expected left/right feet, next_swing, waist_height_m, u_level ({e})") from None
