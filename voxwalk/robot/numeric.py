"""Envelopes given as numbers (``kind: envelope`` YAML), for robots without a URDF here (HRP-2,
the paper's robot): the body height falls one for one with the waist height, the widths come from
the listed postures, the longest step is interpolated between the two given."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import check, field, from_dict, load_yaml
from .tables import ARMS, Envelope, WidthPosture, narrowing_path


@dataclass(frozen=True)
class NumericWidthPosture:
    torso_yaw_rad: float = field(0.0, "waist twist [rad]")
    arms: str = field("standard", "'standard' or 'folded'")
    width_m: float = field(0.75, "body width in this posture [m]")

    def __post_init__(self):
        check(self.arms in ARMS, "arms", "'standard' or 'folded'", self.arms)
        check(self.width_m > 0, "width_m", "a positive width in metres", self.width_m)


@dataclass(frozen=True)
class NumericEnvelope:
    """A robot envelope given as numbers (``kind: envelope`` YAML): the body height falls one for
    one with the waist height, the widths come from the listed postures."""

    kind: str = field("envelope", "must be 'envelope'")
    name: str = field("robot", "robot name")
    note: str = field("", "where the numbers come from")
    standard_waist_height_m: float = field(0.70, "waist height in the standard walking posture [m]")
    standard_height_m: float = field(1.5, "body height in the standard walking posture [m]")
    lowest_waist_height_m: float = field(0.45, "lowest safe waist height [m]")
    camera_below_top_m: float = field(0.15, "camera height below the body's top [m]")
    max_step_length_m: float = field(0.5, "longest step at the standard waist height [m]")
    lowest_max_step_length_m: float = field(0.3, "longest step at the lowest waist height [m]")
    x_front_m: float = field(0.2, "body extent ahead of the feet centre [m]")
    x_back_m: float = field(-0.2, "body extent behind the feet centre [m] (negative)")
    feet_spread_m: float = field(0.19, "distance between the feet centres [m]")
    foot_length_m: float = field(0.22, "sole length [m]")
    vfov_deg: float = field(25.4, "camera vertical field of view [deg]")
    width_postures: tuple[NumericWidthPosture, ...] = field((NumericWidthPosture(),), "standard posture first")

    def __post_init__(self):
        check(self.kind == "envelope", "kind", "'envelope'", self.kind)
        check(0 < self.lowest_waist_height_m <= self.standard_waist_height_m, "lowest_waist_height_m",
              "0 < lowest <= standard_waist_height_m", self.lowest_waist_height_m)
        check(self.standard_height_m > self.standard_waist_height_m, "standard_height_m",
              "a height above the waist", self.standard_height_m)
        check(len(self.width_postures) >= 1, "width_postures", "at least the standard posture")
        check(self.x_back_m <= 0 <= self.x_front_m, "x_back_m", "x_back_m <= 0 <= x_front_m", self.x_back_m)

    def envelope(self, source: str = "") -> Envelope:
        h0, h1 = self.lowest_waist_height_m, self.standard_waist_height_m
        hs = np.array([h1]) if h1 == h0 else np.linspace(h0, h1, max(2, int(round((h1 - h0) / 0.01)) + 1))
        heights = self.standard_height_m - (h1 - hs)
        wp = list(self.width_postures)
        wp = [wp[k] for k in narrowing_path([w.arms for w in wp], np.array([w.width_m for w in wp]))]
        t = (hs - h0) / max(h1 - h0, 1e-12)
        steps = self.lowest_max_step_length_m + t * (self.max_step_length_m - self.lowest_max_step_length_m)
        return Envelope(
            robot=self.name, source=source, waist_heights_m=hs,
            width_postures=[WidthPosture(w.torso_yaw_rad, w.arms) for w in wp],
            height_m=np.repeat(heights[:, None], len(wp), 1),
            width_m=np.tile(np.array([w.width_m for w in wp]), (len(hs), 1)),
            camera_height_m=heights - self.camera_below_top_m, max_step_length_m=steps,
            knee_torque_nm=np.full(len(hs), np.nan), standard_waist_height_m=h1, lowest_waist_height_m=h0,
            lowest_reason="given as a number", x_front_m=self.x_front_m, x_back_m=self.x_back_m,
            feet_spread_m=self.feet_spread_m, foot_length_m=self.foot_length_m, knee_limit_nm=None,
            vfov_rad=math.radians(self.vfov_deg))


def envelope_from_numbers(path: str | Path) -> Envelope:
    data = load_yaml(path)
    return from_dict(NumericEnvelope, data, source=str(path)).envelope(source=str(path))
