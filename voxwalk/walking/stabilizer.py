"""Walking stabiliser: feedback on top of the pattern so that the walk survives the gap between
the model (a point mass, rigid position-controlled joints) and the simulator.

Three terms, each with its own gain in :class:`~voxwalk.walking.config.WalkConfig`:

- attitude: the body roll/pitch measured on the waist is fed back as a counter-rotation of
  the commanded waist (the leg IK turns it into hip/ankle angles), ``k_attitude``;
- CoM: the measured CoM minus the reference shifts the commanded CoM, ``k_com``;
- ankle damping control: the measured ZMP minus the reference tilts the support ankles
  (roll/pitch) with a leak back to zero, ``k_ankle`` / ``ankle_leak_s``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class StabilizerOutput:
    com_offset_m: np.ndarray
    waist_roll_rad: float
    waist_pitch_rad: float
    ankle_rp_rad: np.ndarray  # (2,) roll, pitch added to the ankles of feet in contact


@dataclass
class Stabilizer:
    k_com: float
    k_attitude: float
    k_ankle: float
    ankle_leak_s: float
    dt_s: float
    enabled: bool = True
    max_offset_m: float = 0.05
    max_tilt_rad: float = 0.15
    ankle: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def update(self, com_ref_m: np.ndarray, com_meas_m: np.ndarray, roll_rad: float, pitch_rad: float,
               zmp_ref_m: np.ndarray, zmp_meas_m: np.ndarray | None) -> StabilizerOutput:
        if not self.enabled:
            return StabilizerOutput(np.zeros(2), 0.0, 0.0, np.zeros(2))
        off = np.clip(-self.k_com * (np.asarray(com_meas_m)[:2] - np.asarray(com_ref_m)[:2]),
                      -self.max_offset_m, self.max_offset_m)
        wr = float(np.clip(-self.k_attitude * roll_rad, -self.max_tilt_rad, self.max_tilt_rad))
        wp = float(np.clip(-self.k_attitude * pitch_rad, -self.max_tilt_rad, self.max_tilt_rad))
        if zmp_meas_m is not None and self.k_ankle > 0:
            e = np.asarray(zmp_meas_m) - np.asarray(zmp_ref_m)  # world x, y
            # ZMP too far forward (+x) -> ankle pitch up (toes down less): pitch += k e_x;
            # ZMP too far left (+y) -> roll so that the sole pushes less on its left edge.
            rate = np.array([-self.k_ankle * e[1], self.k_ankle * e[0]])
            self.ankle = self.ankle + self.dt_s * (rate - self.ankle / self.ankle_leak_s)
            self.ankle = np.clip(self.ankle, -self.max_tilt_rad, self.max_tilt_rad)
        return StabilizerOutput(off, wr, wp, self.ankle.copy())
