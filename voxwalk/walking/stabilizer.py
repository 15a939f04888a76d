"""Walking stabiliser: feedback on top of the pattern so that the walk survives the gap between
the model (a point mass, rigid position-controlled joints) and the simulator.

- foot damping control (per foot in contact): the foot's measured centre of pressure minus the
  desired one (the reference ZMP clamped into that sole) rotates the foot target about its
  sole frame (roll, pitch), ``k_foot`` [rad/s per m] with a leak ``foot_leak_s`` back to flat;
  the sole yields where it pushes too hard, so it stays flat on the floor;
- attitude: the measured body roll/pitch counter-rotates the commanded waist, ``k_attitude``;
- CoM: the measured CoM minus the reference shifts the commanded CoM, ``k_com``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class StabilizerOutput:
    com_offset_m: np.ndarray
    waist_roll_rad: float
    waist_pitch_rad: float
    foot_rp_rad: dict  # 'left'/'right' -> (roll, pitch) of the foot target [rad]


@dataclass
class Stabilizer:
    k_com: float
    k_attitude: float
    k_foot: float
    foot_leak_s: float
    dt_s: float
    foot_length_m: float
    foot_width_m: float
    enabled: bool = True
    max_offset_m: float = 0.05
    max_tilt_rad: float = 0.15
    cop_margin_m: float = 0.02
    foot_rp: dict = field(default_factory=lambda: {"left": np.zeros(2), "right": np.zeros(2)})

    def update(self, com_ref_m, com_meas_m, roll_rad: float, pitch_rad: float, zmp_ref_m,
               soles: dict, foot_cop_m: dict, foot_force_n: dict, min_force_n: float) -> StabilizerOutput:
        """``soles``: side -> (x, y, yaw) measured sole pose; ``foot_cop_m``: side -> (2,) or None."""
        if not self.enabled:
            return StabilizerOutput(np.zeros(2), 0.0, 0.0, {s: np.zeros(2) for s in self.foot_rp})
        off = np.clip(-self.k_com * (np.asarray(com_meas_m)[:2] - np.asarray(com_ref_m)[:2]),
                      -self.max_offset_m, self.max_offset_m)
        wr = float(np.clip(-self.k_attitude * roll_rad, -self.max_tilt_rad, self.max_tilt_rad))
        wp = float(np.clip(-self.k_attitude * pitch_rad, -self.max_tilt_rad, self.max_tilt_rad))
        hx = self.foot_length_m / 2 - self.cop_margin_m
        hy = self.foot_width_m / 2 - self.cop_margin_m
        for side in self.foot_rp:
            rp = self.foot_rp[side]
            rate = -rp / self.foot_leak_s
            cop = foot_cop_m.get(side)
            if self.k_foot > 0 and cop is not None and foot_force_n.get(side, 0.0) > min_force_n:
                x, y, yaw = soles[side]
                c, s = math.cos(yaw), math.sin(yaw)
                d = np.array([c * (cop[0] - x) + s * (cop[1] - y), -s * (cop[0] - x) + c * (cop[1] - y)])
                zr = np.asarray(zmp_ref_m)
                dd = np.array([c * (zr[0] - x) + s * (zr[1] - y), -s * (zr[0] - x) + c * (zr[1] - y)])
                dd = np.clip(dd, [-hx, -hy], [hx, hy])
                e = d - dd  # CoP too far forward (+x) -> toes up (pitch -); too far left (+y) -> roll +
                rate = rate + self.k_foot * np.array([e[1], -e[0]])
            self.foot_rp[side] = np.clip(rp + self.dt_s * rate, -self.max_tilt_rad, self.max_tilt_rad)
        return StabilizerOutput(off, wr, wp, {s: v.copy() for s, v in self.foot_rp.items()})
