"""The posture envelope as tables: body height and width over waist height and width posture.

:class:`Envelope` holds what the step planner reads about the robot's body (paper IV-B): per
waist height, the body's height and width in each posture of a narrowing path (waist twist, then
folded arms), the camera height, the longest step the joint ranges allow and the single-support
knee torque. It is pure data (no Pinocchio): computed from the URDF by
:func:`voxwalk.robot.tabulate.compute_envelope`, cached by :mod:`voxwalk.robot.cache`, or given as
numbers by :mod:`voxwalk.robot.numeric`. :class:`EnvelopeConfig` sets how it is computed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..config import check, field, to_dict
from ..errors import VoxwalkError

ARMS = ("standard", "folded")


@dataclass(frozen=True)
class EnvelopeConfig:
    joint_margin_rad: float = field(0.05, "stay this far inside every joint limit [rad]")
    knee_torque_fraction: float = field(0.8, "single-support static knee torque allowed, as a fraction of the "
                                              "knee's effort limit (the rest is left for dynamics)")
    waist_step_m: float = field(0.01, "waist-height grid spacing of the tables [m]")
    waist_search_min_m: float = field(0.45, "lowest waist height tried when searching the safe limit [m]")
    torso_yaw_samples: int = field(15, "number of waist-twist values tabulated from 0 to max_torso_yaw_rad")
    max_torso_yaw_rad: float | None = field(None, "largest waist twist used to narrow the body [rad]; "
                                                  "null = joint limit less joint_margin_rad")
    min_step_length_m: float = field(0.05, "a waist height is unsafe if the joint ranges allow no longer step [m]")
    max_step_search_m: float = field(0.8, "longest step length tried [m]")

    def __post_init__(self):
        check(self.joint_margin_rad >= 0, "joint_margin_rad", "a non-negative angle in radians", self.joint_margin_rad)
        check(0 < self.knee_torque_fraction <= 1, "knee_torque_fraction", "a fraction in (0, 1]",
              self.knee_torque_fraction)
        check(0 < self.waist_step_m <= 0.1, "waist_step_m", "a spacing in (0, 0.1] m", self.waist_step_m)
        check(self.waist_search_min_m > 0, "waist_search_min_m", "a positive height in metres", self.waist_search_min_m)
        check(self.torso_yaw_samples >= 2, "torso_yaw_samples", "at least 2 samples", self.torso_yaw_samples)
        check(self.max_torso_yaw_rad is None or self.max_torso_yaw_rad >= 0, "max_torso_yaw_rad",
              "null or a non-negative angle in radians", self.max_torso_yaw_rad)
        check(self.min_step_length_m > 0, "min_step_length_m", "a positive length in metres", self.min_step_length_m)


@dataclass(frozen=True)
class WidthPosture:
    torso_yaw_rad: float
    arms: str


@dataclass
class Envelope:
    """Tabulated posture envelope of one robot (all lengths in metres, angles in radians).

    ``waist_heights_m`` (nh,) ascending from ``lowest_waist_height_m`` to the standard waist
    height; ``width_postures`` (np,) ordered from the standard posture (index 0) to the narrowest;
    ``height_m`` / ``width_m`` (nh, np) the body's top above the floor and twice its largest
    lateral reach from the path (:attr:`Bounds.width_m`);
    ``camera_height_m``, ``max_step_length_m``, ``knee_torque_nm`` (nh,) at the standard upper
    body; ``x_front_m`` / ``x_back_m`` the body's extent ahead of / behind the feet centre.
    """

    robot: str
    source: str
    waist_heights_m: np.ndarray
    width_postures: list[WidthPosture]
    height_m: np.ndarray
    width_m: np.ndarray
    camera_height_m: np.ndarray
    max_step_length_m: np.ndarray
    knee_torque_nm: np.ndarray
    standard_waist_height_m: float
    lowest_waist_height_m: float
    lowest_reason: str
    x_front_m: float
    x_back_m: float
    feet_spread_m: float
    foot_length_m: float
    knee_limit_nm: float | None = None
    vfov_rad: float = math.radians(25.4)
    standard_torso_pitch_rad: float = 0.0

    def __post_init__(self):
        nh, npost = len(self.waist_heights_m), len(self.width_postures)
        for name, shape in (("height_m", (nh, npost)), ("width_m", (nh, npost)), ("camera_height_m", (nh,)),
                            ("max_step_length_m", (nh,)), ("knee_torque_nm", (nh,))):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != shape:
                raise VoxwalkError(f"envelope {self.robot}: {name}: expected shape {shape}, got {a.shape}")
            setattr(self, name, a)
        self.waist_heights_m = np.asarray(self.waist_heights_m, dtype=np.float64)
        if nh < 1 or np.any(np.diff(self.waist_heights_m) <= 0):
            raise VoxwalkError(f"envelope {self.robot}: waist_heights_m: expected ascending heights")

    # summary numbers
    @property
    def standard_height_m(self) -> float:
        return float(self.height_m[-1, 0])

    @property
    def standard_width_m(self) -> float:
        return float(self.width_m[-1, 0])

    @property
    def narrowest_index(self) -> int:
        return int(np.argmin(self.width_m.max(axis=0)))

    @property
    def narrowest_width_m(self) -> float:
        return float(self.width_m.max(axis=0).min())

    @property
    def lowest_height_m(self) -> float:
        return float(self.height_m[0].max())

    # interpolation in waist height
    def _interp(self, table: np.ndarray, h: float) -> np.ndarray | float:
        hs = self.waist_heights_m
        if len(hs) == 1:
            return table[0]
        h = float(np.clip(h, hs[0], hs[-1]))
        i = int(np.clip(np.searchsorted(hs, h) - 1, 0, len(hs) - 2))
        t = (h - hs[i]) / (hs[i + 1] - hs[i])
        return (1 - t) * table[i] + t * table[i + 1]

    def robot_height_m(self, waist_height_m: float, posture: int | None = None) -> float:
        row = self._interp(self.height_m, waist_height_m)
        return float(row.max() if posture is None else row[posture])

    def body_height_table(self, waist_heights_m: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`robot_height_m` (any width posture)."""
        return np.interp(np.asarray(waist_heights_m, dtype=np.float64), self.waist_heights_m,
                         self.height_m.max(axis=1))

    def robot_width_m(self, waist_height_m: float, posture: int) -> float:
        return float(self._interp(self.width_m, waist_height_m)[posture])

    # continuous position u along the narrowing path (0 = standard, n-1 = narrowest): the waist
    # twist is interpolated between samples of the same arm posture; between an arm posture and
    # the next (a fold) the narrower posture applies as soon as u passes the earlier one
    def _continuous(self, i: int) -> bool:
        return self.width_postures[i].arms == self.width_postures[i + 1].arms

    def _split(self, u: float) -> tuple[int, float]:
        n = len(self.width_postures)
        u = float(np.clip(u, 0.0, n - 1))
        i = min(int(math.floor(u)), max(n - 2, 0))
        return i, u - i

    def width_at(self, waist_height_m: float, u: float) -> float:
        """Body width [m] at posture ``u`` along the narrowing path."""
        row = self._interp(self.width_m, waist_height_m)
        if len(row) == 1:
            return float(row[0])
        i, t = self._split(u)
        if t <= 1e-12:
            return float(row[i])
        if self._continuous(i):
            return float((1 - t) * row[i] + t * row[i + 1])
        return float(row[i + 1])

    def posture_at(self, u: float) -> WidthPosture:
        if len(self.width_postures) == 1:
            return self.width_postures[0]
        i, t = self._split(u)
        a, b = self.width_postures[i], self.width_postures[i + 1]
        if t <= 1e-12:
            return a
        if self._continuous(i):
            return WidthPosture((1 - t) * a.torso_yaw_rad + t * b.torso_yaw_rad, a.arms)
        return b

    def u_for_width(self, waist_height_m: float, width_m: float) -> float:
        """Smallest u whose body width is <= ``width_m`` (the narrowest end if none is)."""
        row = self._interp(self.width_m, waist_height_m)
        n = len(row)
        if row[0] <= width_m + 1e-12 or n == 1:
            return 0.0
        for i in range(n - 1):
            if row[i + 1] <= width_m + 1e-12:
                if self._continuous(i) and row[i] > row[i + 1]:
                    return i + float(np.clip((row[i] - width_m) / (row[i] - row[i + 1]), 0.0, 1.0))
                return float(i + 1)
        return float(n - 1)

    def camera_height_at(self, waist_height_m: float) -> float:
        return float(self._interp(self.camera_height_m, waist_height_m))

    def step_length_limit_m(self, waist_height_m: float) -> float:
        return float(self._interp(self.max_step_length_m, waist_height_m))

    def waist_for_height(self, robot_height_m: float) -> float | None:
        """Highest tabulated-interpolated waist height whose body height (any width posture)
        is <= ``robot_height_m``; None if even the lowest safe waist is too tall."""
        hs, H = self.waist_heights_m, self.height_m.max(axis=1)
        if robot_height_m < H[0]:
            return None
        if robot_height_m >= H[-1]:
            return float(hs[-1])
        k = int(np.searchsorted(H, robot_height_m, side="right") - 1)  # H ascending with h
        t = (robot_height_m - H[k]) / max(H[k + 1] - H[k], 1e-12)
        return float(hs[k] + t * (hs[k + 1] - hs[k]))

    def summary(self) -> dict:
        n = self.narrowest_index
        return {
            "robot": self.robot, "source": self.source,
            "standard_waist_height_m": round(self.standard_waist_height_m, 4),
            "standard_height_m": round(self.standard_height_m, 4),
            "standard_width_m": round(self.standard_width_m, 4),
            "narrowest_width_m": round(self.narrowest_width_m, 4),
            "narrowest_posture": asdict(self.width_postures[n]),
            "lowest_waist_height_m": round(self.lowest_waist_height_m, 4),
            "lowest_height_m": round(self.lowest_height_m, 4),
            "lowest_reason": self.lowest_reason,
            "standard_camera_height_m": round(float(self.camera_height_m[-1]), 4),
            "standard_max_step_length_m": round(float(self.max_step_length_m[-1]), 4),
            "lowest_max_step_length_m": round(float(self.max_step_length_m[0]), 4),
            "knee_torque_at_lowest_nm": round(float(self.knee_torque_nm[0]), 1),
            "knee_limit_nm": self.knee_limit_nm,
        }

    def to_json(self) -> dict:
        d = {k: to_dict(v) for k, v in self.__dict__.items()}
        for k, v in d.items():
            if isinstance(v, np.ndarray):
                d[k] = v.tolist()
        d["width_postures"] = [asdict(w) for w in self.width_postures]
        return d

    @classmethod
    def from_json(cls, d: dict) -> "Envelope":
        d = dict(d)
        d["width_postures"] = [WidthPosture(**w) for w in d["width_postures"]]
        for k in ("waist_heights_m", "height_m", "width_m", "camera_height_m", "max_step_length_m", "knee_torque_nm"):
            d[k] = np.asarray(d[k], dtype=np.float64)
        return cls(**d)


def narrowing_path(arms: list[str], widths: np.ndarray) -> list[int]:
    """Indices of a monotone narrowing path through the width postures: the standard arms with
    the waist twisted further and further, then (where narrower still) the folded arms from the
    widest to the narrowest twist. Index 0 (the standard posture) comes first; a posture is kept
    only if it is narrower than the one before, so the planner moves along one path in joint space
    instead of zig-zagging between arm postures of similar width."""
    path: list[int] = []
    for fam in ARMS:
        ks = [k for k in range(len(arms)) if arms[k] == fam]
        if fam == "standard" and 0 in ks:
            ks = [0] + sorted((k for k in ks if k != 0), key=lambda k: (-widths[k], k))
        else:
            ks = sorted(ks, key=lambda k: (-widths[k], k))
        for k in ks:
            if not path or widths[k] < widths[path[-1]] - 1e-6:
                path.append(k)
    return path
