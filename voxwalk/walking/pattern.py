"""Footsteps -> per-tick references (ZMP, feet, CoM height, upper body) -> preview-control CoM.

The paper's biped pattern generator (IV-A, Fig. 8): step information (waist height, next foot
pose, single/double support durations, upper-body posture) goes in; waist and feet
trajectories in the world frame and the ZMP come out. Timeline of a walk::

    [initial double support: ZMP centre -> first support foot]
    per step: [double support: ZMP ramps to the support foot][single support: swing foot moves]
    [final double support: ZMP ramps to the feet centre][hold]

The CoM height changes smoothly over each step (quintic blend from the previous step's height).
With a vertical acceleration the point-mass ZMP is ``p = c - z c'' / (g + z'')`` = the cart-table
output with the effective height ``z_eff = z g / (g + z'')``. The controller runs with the gains
of the actual height z and tracks a corrected reference ``p_ref + (z_eff - z) c''_pred / g``
where ``c''_pred`` comes from a dry run of the controller over the known timeline (repeated
twice, from the current state, whenever steps are added): the ZMP error the vertical motion
causes is compensated, not ignored. ``Sample.zmp_model_m`` is the exact point-mass ZMP.

:class:`PatternGenerator` is an object you feed steps to (``add_steps``) and tick every
``dt_s`` (``tick()``); it never touches the simulator.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import VoxwalkError
from ..formats.plan import Step
from ..geometry import GRAVITY_M_S2
from .preview import GainTable, PreviewAxis


@dataclass(frozen=True)
class GeneratorParams:
    """Robot-independent numbers of the pattern generator (the walk config fills them in)."""

    dt_s: float = 0.005
    preview_s: float = 1.6
    q_e: float = 1.0
    r: float = 1e-6
    initial_hold_s: float = 1.0     # ZMP held at the feet centre first (the preview needs a lead-in)
    initial_ds_s: float = 1.0
    final_ds_s: float = 0.8
    final_hold_s: float = 1.0
    swing_clearance_m: float = 0.05
    zmp_offset_x_m: float = 0.0       # ZMP target ahead of the ankle on the sole [m]
    zmp_inward_m: float = 0.0         # ZMP target moved from the sole centre toward the other foot [m]
    com_from_waist_z_m: float = -0.142  # CoM height minus waist height in the initial posture
    vertical_correction: bool = True  # account for z'' in the cart-table output (False: ignore it)


@dataclass
class UpperBody:
    """Planned upper body at one instant: waist twist/pitch, arm fold share 0..1, neck pitch,
    plus optional extra joint offsets [rad] by name (scripted arm motions)."""

    torso_yaw_rad: float = 0.0
    torso_pitch_rad: float = 0.0
    fold: float = 0.0
    neck_pitch_rad: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)


@dataclass
class Sample:
    """One 5 ms tick of the pattern (world frame)."""

    t_s: float
    com_m: np.ndarray          # (3,) CoM from the preview controller (z from the step heights)
    com_vel_m_s: np.ndarray    # (3,)
    zmp_ref_m: np.ndarray      # (2,) reference ZMP
    zmp_model_m: np.ndarray    # (2,) ZMP of the cart-table model (with the z'' correction)
    left_foot: np.ndarray      # (4,) x, y, z, yaw of the left sole
    right_foot: np.ndarray     # (4,)
    contact: tuple[bool, bool]  # (left, right) planned in contact
    waist_yaw_rad: float
    waist_z_m: float
    upper: UpperBody
    step_index: int            # -1 before the first step / after the last


def blend(s: np.ndarray) -> np.ndarray:
    """Smooth 0 -> 1 (zero velocity and acceleration at both ends): quintic."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _foot_zmp(p: "GeneratorParams", f: np.ndarray, side: float) -> np.ndarray:
    """ZMP target on a sole: offset forward and inward (side +1 left, -1 right)."""
    c, s = math.cos(f[3]), math.sin(f[3])
    ox, oy = p.zmp_offset_x_m, -side * p.zmp_inward_m
    return f[:2] + np.array([c * ox - s * oy, s * ox + c * oy])

def _segment(rows: list, p: "GeneratorParams", n: int, zmp_a, zmp_b, lf_a, lf_b, rf_a, rf_b, swing: str | None,
             z_a, z_b, up_a: UpperBody, up_b: UpperBody, z_frac: tuple[float, float], idx: int) -> None:
    """Append ``n`` ticks to ``rows``: the ZMP from ``zmp_a`` to ``zmp_b`` (at once when a foot
    swings), the swing foot from its ``_a`` to its ``_b`` pose, height and upper body blended."""
    for i in range(n):
        s = (i + 1) / n
        b = float(blend(np.array(s)))
        zmp = zmp_a + (zmp_b - zmp_a) * (s if swing is None else 1.0)
        # height and upper body blend over the whole step (z_frac maps s into the step)
        sz = z_frac[0] + (z_frac[1] - z_frac[0]) * s
        bz = float(blend(np.array(sz)))
        l, r = lf_a.copy(), rf_a.copy()
        cl, cr = True, True
        if swing is not None:
            a, bb = (lf_a, lf_b) if swing == "left" else (rf_a, rf_b)
            f = a.copy()
            f[:2] = a[:2] + (bb[:2] - a[:2]) * b
            f[3] = a[3] + _wrap(bb[3] - a[3]) * b
            f[2] = p.swing_clearance_m * 0.5 * (1 - math.cos(2 * math.pi * s)) if 0 < s < 1 else 0.0
            if swing == "left":
                l, cl = f, s >= 1.0
            else:
                r, cr = f, s >= 1.0
        up = UpperBody(
            up_a.torso_yaw_rad + (up_b.torso_yaw_rad - up_a.torso_yaw_rad) * bz,
            up_a.torso_pitch_rad + (up_b.torso_pitch_rad - up_a.torso_pitch_rad) * bz,
            up_a.fold + (up_b.fold - up_a.fold) * bz,
            up_a.neck_pitch_rad + (up_b.neck_pitch_rad - up_a.neck_pitch_rad) * bz)
        rows.append(dict(zmp=zmp, lf=l, rf=r, cl=cl, cr=cr, wz=z_a + (z_b - z_a) * bz, up=up, idx=idx))


class Timeline:
    """Per-tick reference arrays built from an initial stance and a list of steps."""

    def __init__(self, params: GeneratorParams, left0: np.ndarray, right0: np.ndarray,
                 waist_z0_m: float, upper0: UpperBody, steps: list[Step]):
        p = params
        dt = p.dt_s
        rows: list[dict] = []
        lf, rf = np.array(left0, float), np.array(right0, float)
        z_prev = waist_z0_m
        up_prev = upper0
        seg = functools.partial(_segment, rows, p)       # seg(n, ...): append n ticks to rows
        foot_zmp = functools.partial(_foot_zmp, p)

        n_init = max(1, int(round(p.initial_ds_s / dt)))
        centre = 0.5 * (foot_zmp(lf, 1.0) + foot_zmp(rf, -1.0))
        n_hold0 = int(round(p.initial_hold_s / dt))
        if n_hold0 > 0:
            seg(n_hold0, centre, centre, lf, lf, rf, rf, None, z_prev, z_prev, up_prev, up_prev, (0, 0), -1)
        cur_zmp = centre
        if steps:
            sup0 = rf if steps[0].swing_foot == "left" else lf
            sup0_side = -1.0 if steps[0].swing_foot == "left" else 1.0
            seg(n_init, centre, foot_zmp(sup0, sup0_side), lf, lf, rf, rf, None, z_prev, z_prev, up_prev, up_prev, (0, 0), -1)
            cur_zmp = foot_zmp(sup0, sup0_side)
        else:
            seg(n_init, centre, centre, lf, lf, rf, rf, None, z_prev, z_prev, up_prev, up_prev, (0, 0), -1)
        for k, st in enumerate(steps):
            sup = rf if st.swing_foot == "left" else lf
            sup_side = -1.0 if st.swing_foot == "left" else 1.0
            target = np.array([st.foot.x_m, st.foot.y_m, 0.0, st.foot.yaw_rad])
            up_b = UpperBody(st.torso_yaw_rad, st.torso_pitch_rad, 1.0 if st.arms == "folded" else 0.0,
                             st.neck_pitch_rad)
            n_ds = int(round(st.double_support_s / dt))
            n_ss = max(1, int(round(st.single_support_s / dt)))
            frac_ds = n_ds / (n_ds + n_ss)
            if k > 0 and n_ds > 0:
                seg(n_ds, cur_zmp, foot_zmp(sup, sup_side), lf, lf, rf, rf, None, z_prev, st.waist_height_m, up_prev, up_b,
                    (0.0, frac_ds), k)
            elif n_ds > 0:  # first step: the initial double support already moved the ZMP
                seg(n_ds, foot_zmp(sup, sup_side), foot_zmp(sup, sup_side), lf, lf, rf, rf, None, z_prev, st.waist_height_m, up_prev,
                    up_b, (0.0, frac_ds), k)
            new_lf = target if st.swing_foot == "left" else lf
            new_rf = target if st.swing_foot == "right" else rf
            seg(n_ss, foot_zmp(sup, sup_side), foot_zmp(sup, sup_side), lf, new_lf, rf, new_rf, st.swing_foot, z_prev, st.waist_height_m,
                up_prev, up_b, (frac_ds, 1.0), k)
            lf, rf = new_lf, new_rf
            cur_zmp = foot_zmp(sup, sup_side)
            z_prev, up_prev = st.waist_height_m, up_b
        self.steps_end = len(rows)  # first tick after the last step (final double support)
        end = 0.5 * (foot_zmp(lf, 1.0) + foot_zmp(rf, -1.0))
        n_fin = max(1, int(round(p.final_ds_s / dt)))
        seg(n_fin, cur_zmp, end, lf, lf, rf, rf, None, z_prev, z_prev, up_prev, up_prev, (1, 1), -1)
        n_hold = int(round(p.final_hold_s / dt))
        seg(max(n_hold, 1), end, end, lf, lf, rf, rf, None, z_prev, z_prev, up_prev, up_prev, (1, 1), -1)

        self.n = len(rows)
        self.zmp = np.array([r["zmp"] for r in rows])             # (n, 2)
        self.left = np.array([r["lf"] for r in rows])             # (n, 4)
        self.right = np.array([r["rf"] for r in rows])            # (n, 4)
        self.contact = np.array([[r["cl"], r["cr"]] for r in rows])  # (n, 2)
        self.waist_z = np.array([r["wz"] for r in rows])          # (n,)
        self.upper = [r["up"] for r in rows]
        self.step_index = np.array([r["idx"] for r in rows])
        self.com_z = self.waist_z + p.com_from_waist_z_m
        zd = np.gradient(self.com_z, dt)
        self.com_zdd = np.gradient(zd, dt)
        self.com_zd = zd
        self.z_eff = self.com_z * GRAVITY_M_S2 / (GRAVITY_M_S2 + self.com_zdd)
        self.zmp_ctrl = self.zmp.copy()  # reference the controller tracks (see _correct_reference)
        self.duration_s = self.n * dt


class PatternGenerator:
    """Stateful ZMP preview-control pattern generator.

    ``add_steps`` appends steps (they must start after the tick reached so far plus the
    preview horizon for a smooth result); ``tick()`` returns the next :class:`Sample`."""

    def __init__(self, params: GeneratorParams, left0: np.ndarray, right0: np.ndarray, waist_z0_m: float,
                 upper0: UpperBody | None = None):
        self.p = params
        self.table = GainTable(params.dt_s, params.preview_s, params.q_e, params.r)
        self.left0, self.right0 = np.asarray(left0, float), np.asarray(right0, float)
        if self.left0.shape != (4,) or self.right0.shape != (4,):
            raise ValueError("PatternGenerator: feet poses must be (x, y, z, yaw)")
        self.waist_z0_m = waist_z0_m
        self.upper0 = upper0 or UpperBody()
        self.steps: list[Step] = []
        self.k = 0
        self.timeline = Timeline(params, self.left0, self.right0, waist_z0_m, self.upper0, [])
        self.axis = PreviewAxis(self.table, 0.5 * (self.left0[:2] + self.right0[:2]))

    def add_steps(self, steps: list[Step]) -> None:
        if steps and self.k > self.timeline.steps_end:
            raise VoxwalkError(f"pattern generator: steps added at t = {self.k * self.p.dt_s:.2f} s, after the "
                               f"previous steps ended ({self.timeline.steps_end * self.p.dt_s:.2f} s); "
                               "add steps before the last one is walked")
        self.steps.extend(steps)
        self.timeline = Timeline(self.p, self.left0, self.right0, self.waist_z0_m, self.upper0, self.steps)
        if self.p.vertical_correction:
            self._correct_reference()

    def _correct_reference(self, iterations: int = 2) -> None:
        """Dry-run the controller from the current state to the end of the timeline and shift
        the reference by (z_eff - z) c'' / g so that the exact ZMP lands on p_ref."""
        tl, N = self.timeline, self.table.n_preview
        k0 = self.k
        dz = (tl.z_eff - tl.com_z) / GRAVITY_M_S2
        if np.max(np.abs(dz[k0:])) < 1e-9:
            return
        for _ in range(iterations):
            ax = PreviewAxis(self.table, self.axis.x[0].copy())
            ax.x, ax.e_sum = self.axis.x.copy(), self.axis.e_sum.copy()
            cdd = np.zeros((tl.n, 2))
            for j in range(k0, tl.n):
                idx = np.minimum(np.arange(j, j + N + 1), tl.n - 1)
                cdd[j] = ax.x[2]
                ax.step(tl.zmp_ctrl[idx], float(tl.com_z[j]))
            tl.zmp_ctrl[k0:] = tl.zmp[k0:] + dz[k0:, None] * cdd[k0:]

    @property
    def done(self) -> bool:
        return self.k >= self.timeline.n

    @property
    def duration_s(self) -> float:
        return self.timeline.duration_s

    def tick(self) -> Sample:
        tl, k, N = self.timeline, self.k, self.table.n_preview
        if k >= tl.n:
            raise VoxwalkError("pattern generator: ticked past the end of the walk")
        idx = np.minimum(np.arange(k, k + N + 1), tl.n - 1)
        x_now = self.axis.x.copy()
        self.axis.step(tl.zmp_ctrl[idx], float(tl.com_z[k]))
        p_model = x_now[0] - tl.z_eff[k] / GRAVITY_M_S2 * x_now[2]
        self.k += 1
        lf, rf = tl.left[k], tl.right[k]
        yaw = 0.5 * (lf[3] + rf[3]) if abs(lf[3] - rf[3]) < math.pi else lf[3]
        com = np.array([x_now[0, 0], x_now[0, 1], tl.com_z[k]])
        vel = np.array([x_now[1, 0], x_now[1, 1], tl.com_zd[k]])
        return Sample(t_s=k * self.p.dt_s, com_m=com, com_vel_m_s=vel, zmp_ref_m=tl.zmp[k].copy(),
                      zmp_model_m=p_model, left_foot=lf.copy(), right_foot=rf.copy(),
                      contact=(bool(tl.contact[k, 0]), bool(tl.contact[k, 1])), waist_yaw_rad=float(yaw),
                      waist_z_m=float(tl.waist_z[k]), upper=tl.upper[k], step_index=int(tl.step_index[k]))


def exact_zmp(com_xy_m: np.ndarray, com_z_m: np.ndarray, dt_s: float) -> np.ndarray:
    """ZMP of a point mass moving along (x, y, z)(t) sampled every dt_s, including z''
    (p = c - z c'' / (g + z'')). Shapes: (n, 2), (n,) -> (n, 2)."""
    com_xy_m = np.asarray(com_xy_m, float)
    if com_xy_m.ndim != 2 or com_xy_m.shape[1] != 2 or com_z_m.shape != (com_xy_m.shape[0],):
        raise ValueError(f"exact_zmp: expected (n, 2) and (n,), got {com_xy_m.shape}, {com_z_m.shape}")
    cdd = np.gradient(np.gradient(com_xy_m, dt_s, axis=0), dt_s, axis=0)
    zdd = np.gradient(np.gradient(com_z_m, dt_s), dt_s)
    return com_xy_m - (com_z_m / (GRAVITY_M_S2 + zdd))[:, None] * cdd
