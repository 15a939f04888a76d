"""Body images of posture *changes* (:class:`TransitionImages`).

During a step the walker blends waist height, waist yaw and the arms' fold share together
(:class:`voxwalk.walking.pattern.Timeline`), so the body passes through postures that neither the
posture before nor the one after holds: unfolding the arms while the waist turns swings the hand
out sideways (on ``nav/duck_twist_fold`` the left gripper grazed the opening's jamb 0.35 m beside
the pelvis at mid-change). The path's footstep placement checks such a step against these images.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..robot.config import RobotConfig
from ..robot.envelope import EnvelopeConfig, Posture, PostureModel
from .body import BodyModel, PostureClass, posture_image

TRANSITION_SAMPLES = 9  # postures sampled along a posture change (both ends included)


TWIST_CHANGE_TOL_RAD = 0.2  # a waist twist by less, arms unchanged, stays inside its two ends' images
# (the body turned in between bulges out by r (1 - cos(dyaw / 2)): 3 mm at 0.6 m, under the margins)


def changes_upper_body(a: PostureClass, b: PostureClass) -> bool:
    """Whether the step from class ``a`` to ``b`` takes the body through postures that neither
    image holds: the arms move (the hand swings out while they fold and the waist turns), or the
    waist twists by more than ``TWIST_CHANGE_TOL_RAD``."""
    return a.arms != b.arms or abs(a.torso_yaw_rad - b.torso_yaw_rad) > TWIST_CHANGE_TOL_RAD


class TransitionImages:
    """Body images of posture *changes*: for classes ``a`` -> ``b`` of a ladder, the postures the
    walker passes through during the step (waist height, waist yaw and arm fold share blended
    together from ``a`` to ``b``, as :class:`voxwalk.walking.pattern.Timeline` does), sampled at
    ``TRANSITION_SAMPLES`` shares, with the margins of the ladder's config: a
    :class:`BodyModel` whose class ``k`` is the union of the postures at shares ``k / n`` and
    ``(k + 1) / n`` (``n = TRANSITION_SAMPLES - 1``); computed on first use and kept (about 0.1 s
    per sample)."""

    def __init__(self, robot: RobotConfig, body: BodyModel, env_cfg: EnvelopeConfig = EnvelopeConfig()):
        self.robot, self.body, self.env_cfg = robot, body, env_cfg
        self._pm: PostureModel | None = None
        self._models: dict[tuple[int, int], BodyModel] = {}

    @staticmethod
    def intervals(s_lo: float, s_hi: float) -> range:
        """The classes (share intervals) of a change model that overlap shares [s_lo, s_hi]."""
        n = TRANSITION_SAMPLES - 1
        return range(max(0, min(n - 1, int(math.floor(s_lo * n)))), max(0, min(n - 1, int(math.ceil(s_hi * n) - 1))) + 1)

    def model(self, a: int, b: int) -> BodyModel:
        key = (a, b)
        if key not in self._models:
            if self._pm is None:
                self._pm = PostureModel(self.robot, self.env_cfg)
            ca, cb = self.body.classes[a], self.body.classes[b]
            fa, fb = float(ca.arms == "folded"), float(cb.arms == "folded")
            shares = np.linspace(0.0, 1.0, TRANSITION_SAMPLES)
            at = [Posture(ca.waist_height_m + (cb.waist_height_m - ca.waist_height_m) * s,
                          ca.torso_yaw_rad + (cb.torso_yaw_rad - ca.torso_yaw_rad) * s, None, fold=fa + (fb - fa) * s)
                  for s in shares]
            res, classes, images, levels = self.body.res_m, [], [], []
            sway = tuple(max(a_, b_) for a_, b_ in zip(ca.sway_m, cb.sway_m))  # the larger of the two ends'
            for k in range(len(shares) - 1):
                img, lev, top, _ = posture_image(self._pm, at[k:k + 2], res, self.body.cfg, self.body.half_x, sway)
                classes.append(dataclasses.replace(ca, index=k, height_m=round(float(top.max()), 4)))
                images.append(img)
                levels.append(lev)
            self._models[key] = BodyModel(classes, np.stack(images), np.stack(levels), res, self.body.cfg,
                                          self.body.robot)
        return self._models[key]


__all__ = ["TRANSITION_SAMPLES", "TWIST_CHANGE_TOL_RAD", "TransitionImages", "changes_upper_body"]
