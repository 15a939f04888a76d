"""Computing a robot's posture envelope from its URDF.

:func:`compute_envelope` tabulates the measurements of :class:`~voxwalk.robot.posture.PostureModel`
over a grid of waist heights and width postures and derives the standard walking posture, the
narrowest achievable width, the lowest safe waist height (joint limits, the knee-torque margin and
a minimum step) and the longest step the joint ranges allow at each waist height (the reach of
:mod:`voxwalk.robot.kinematics`). Use :func:`voxwalk.robot.cache.robot_envelope`, which caches it.
"""

from __future__ import annotations

import numpy as np

from .config import RobotConfig
from .posture import Posture, PostureModel
from .tables import Envelope, EnvelopeConfig, WidthPosture, narrowing_path


def width_postures(pm: PostureModel) -> list[WidthPosture]:
    """The waist twists from 0 to the joint limit (less the margin, or ``max_torso_yaw_rad``),
    with the standard arms and, if the robot has them, the folded arms."""
    ec = pm.env_cfg
    iq = pm.robot.idx_q(pm.cfg.joints.waist_yaw)
    lim = min(abs(pm.lo[iq]), abs(pm.hi[iq])) - ec.joint_margin_rad
    ymax = lim if ec.max_torso_yaw_rad is None else min(ec.max_torso_yaw_rad, lim)
    yaws = np.linspace(0.0, max(ymax, 0.0), ec.torso_yaw_samples)
    arms = ["standard"] + (["folded"] if pm.cfg.folded_arms else [])
    return [WidthPosture(float(y), a) for a in arms for y in yaws]


def _rule_broken(pm: PostureModel, h_next: float, h: float, knee_lim: float) -> str:
    """Why the standard posture at ``h_next`` is unsafe ('' if it is safe); ``h`` is the last safe height."""
    ec = pm.env_cfg
    q, ok = pm.pose(Posture(h_next))
    bad = pm.within_limits(q)
    tau = max(pm.knee_torque_nm(q, "left"), pm.knee_torque_nm(q, "right"))
    if not ok:
        return f"leg IK fails below {h:.3f} m"
    if bad:
        return f"joint {bad} within {ec.joint_margin_rad} rad of its limit below {h:.3f} m"
    if tau > ec.knee_torque_fraction * knee_lim:
        return (f"single-support knee torque {tau:.0f} N*m > {ec.knee_torque_fraction:g} x "
                f"{knee_lim:.0f} N*m below {h:.3f} m")
    if pm.max_step_length_m(h_next) < ec.min_step_length_m:
        return f"joint ranges allow no step >= {ec.min_step_length_m} m below {h:.3f} m"
    return ""


def lowest_waist_height(pm: PostureModel) -> tuple[float, str]:
    """(lowest safe waist height [m], the rule that stops it): walk down from the standard
    height in ``waist_step_m`` steps until a rule breaks."""
    ec = pm.env_cfg
    knee_lim = pm.knee_limit_nm()
    h = pm.std_waist_height_m
    while True:
        h_next = round(h - ec.waist_step_m, 6)
        if h_next < ec.waist_search_min_m:
            return h, f"search floor waist_search_min_m = {ec.waist_search_min_m} m"
        reason = _rule_broken(pm, h_next, h, knee_lim)
        if reason:
            return h, reason
        h = h_next


def _measure(pm: PostureModel, hs: np.ndarray, posts: list[WidthPosture], progress: bool, name: str) -> dict:
    """The tables over waist heights ``hs`` x width postures ``posts`` (columns in ``posts`` order)."""
    H = np.zeros((len(hs), len(posts)))
    W = np.zeros_like(H)
    cam, step, tau = np.zeros(len(hs)), np.zeros(len(hs)), np.zeros(len(hs))
    x_front, x_back = -np.inf, np.inf
    it = range(len(hs))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"envelope {name}", unit="height")
    for i in it:
        for k, wp in enumerate(posts):
            q, _ = pm.pose(Posture(float(hs[i]), wp.torso_yaw_rad, None, wp.arms))
            b = pm.bounds(q)
            H[i, k], W[i, k] = b.height_m, b.width_m
            if k == 0:
                if i == len(hs) - 1:  # depth of the standard posture (the cross-section is extruded over it)
                    x_front, x_back = b.x_max_m, b.x_min_m
                cam[i] = b.camera_height_m
                tau[i] = max(pm.knee_torque_nm(q, "left"), pm.knee_torque_nm(q, "right"))
        step[i] = pm.max_step_length_m(float(hs[i]))
    return dict(height_m=H, width_m=W, camera_height_m=cam, max_step_length_m=step, knee_torque_nm=tau,
                x_front_m=float(x_front), x_back_m=float(x_back))


def compute_envelope(cfg: RobotConfig, env_cfg: EnvelopeConfig = EnvelopeConfig(), progress: bool = False) -> Envelope:
    """Tabulate the envelope of ``cfg`` from its URDF (a few seconds; use :func:`robot_envelope`)."""
    pm = PostureModel(cfg, env_cfg)
    h_std = pm.std_waist_height_m
    lowest, reason = lowest_waist_height(pm)
    n = max(2, int(round((h_std - lowest) / env_cfg.waist_step_m)) + 1)
    hs = np.linspace(lowest, h_std, n) if h_std > lowest else np.array([h_std])
    posts = width_postures(pm)
    t = _measure(pm, hs, posts, progress, cfg.name)
    order = narrowing_path([p.arms for p in posts], t["width_m"].max(axis=0))
    t["height_m"], t["width_m"] = t["height_m"][:, order], t["width_m"][:, order]
    return Envelope(robot=cfg.name, source=str(cfg.source), waist_heights_m=hs,
                    width_postures=[posts[k] for k in order], **t,
                    standard_waist_height_m=float(h_std), lowest_waist_height_m=float(lowest), lowest_reason=reason,
                    feet_spread_m=float(pm.sole_y["left"] - pm.sole_y["right"]), foot_length_m=cfg.foot_length_m,
                    knee_limit_nm=pm.knee_limit_nm(), vfov_rad=cfg.rig.camera.vfov_rad,
                    standard_torso_pitch_rad=pm.std_torso_pitch_rad)
