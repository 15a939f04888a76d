"""What the walker can really do: step limits and body sway, for the navigation planner.

``configs/robots/<robot>_gait.yaml`` holds numbers measured in PyBullet by ``benchmarks/gait.py``
(``--write``); :func:`load_gait` reads and validates them into a frozen :class:`GaitLimits`::

    g = load_gait("talos")
    g.max_forward_step_m                       # landing foot ahead of the support foot [m], every posture
    g.limits_for("ducked").max_side_step_m     # the same per posture
    g.sway_for("side", "ducked").body_left_m   # upper body beyond its static extent, to the left [m]
    g.lateral_margin_m("standard")             # worst left/right sway of that posture over the step types

Frames and conventions: sizes are in the robot's heading frame (x forward, y left). A forward step of
``s`` lands the swing foot ``s`` ahead of the support foot (the swing foot moves ``2 s``); a side step of
``w`` moves the outer foot ``w`` sideways (the feet spread grows from the nominal spread by ``w``, then
the other foot follows); a turn step changes the swing foot's yaw by ``r`` (turn in place about the
feet centre, the foot on the turning side first). Sway is measured against the ideal body pose between
the planned feet (mid-point of the two sole references, mean foot yaw): ``pelvis_*`` is the pelvis
(base) position's largest excursion from that point, ``body_*`` the largest excursion of the upper
body's collision geometry (pelvis, torso, arms, head; legs excluded) beyond the same posture standing
still (so it adds to the posture envelope's width/length). Each sway value already includes the
file's ``sway_margin_m``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config import check, field, from_dict, load_yaml
from ..errors import ConfigError

STEP_TYPES = ("forward", "backward", "side", "turn")
POSTURES = ("standard", "ducked", "twisted_folded")


@dataclass(frozen=True)
class StepLimits:
    """Largest steps of one posture (after the safety factor)."""

    waist_height_m: float = field(1.019, "waist (pelvis) height of this posture [m]")
    torso_yaw_rad: float = field(0.0, "waist twist of this posture [rad]")
    arms: str = field("standard", "arm posture: 'standard' or 'folded'")
    max_forward_step_m: float = field(0.2, "largest landing-foot advance over the support foot [m] (0 = none)")
    max_backward_step_m: float = field(0.0, "largest backward step [m] (0 = not supported)")
    max_side_step_m: float = field(0.1, "largest sideways move of the outer foot per step [m]")
    max_turn_step_rad: float = field(0.2, "largest foot yaw change per step (turn in place) [rad]")

    def __post_init__(self):
        check(self.waist_height_m > 0, "waist_height_m", "a positive height [m]", self.waist_height_m)
        check(self.arms in ("standard", "folded"), "arms", "'standard' or 'folded'", self.arms)
        check(0 <= self.max_forward_step_m <= 1.0, "max_forward_step_m", "a length in [0, 1] m", self.max_forward_step_m)
        check(0 <= self.max_backward_step_m <= 1.0, "max_backward_step_m", "a length in [0, 1] m",
              self.max_backward_step_m)
        check(0 <= self.max_side_step_m <= 1.0, "max_side_step_m", "a length in [0, 1] m", self.max_side_step_m)
        check(0 <= self.max_turn_step_rad <= 3.15, "max_turn_step_rad", "an angle in [0, pi] rad",
              self.max_turn_step_rad)


@dataclass(frozen=True)
class SwayEnvelope:
    """Largest body excursions [m] while stepping, in the heading frame (all >= 0)."""

    pelvis_left_m: float = field(0.0, "pelvis left (+y) of the mid-feet point [m]")
    pelvis_right_m: float = field(0.0, "pelvis right (-y) of the mid-feet point [m]")
    pelvis_forward_m: float = field(0.0, "pelvis ahead of the mid-feet point [m]")
    pelvis_back_m: float = field(0.0, "pelvis behind the mid-feet point [m]")
    body_left_m: float = field(0.0, "upper body beyond its static extent to the left [m]")
    body_right_m: float = field(0.0, "upper body beyond its static extent to the right [m]")
    body_forward_m: float = field(0.0, "upper body beyond its static extent forward [m]")
    body_back_m: float = field(0.0, "upper body beyond its static extent backward [m]")

    def __post_init__(self):
        for name in ("pelvis_left_m", "pelvis_right_m", "pelvis_forward_m", "pelvis_back_m", "body_left_m",
                     "body_right_m", "body_forward_m", "body_back_m"):
            v = getattr(self, name)
            check(0 <= v <= 1.0, name, "a distance in [0, 1] m", v)


@dataclass(frozen=True)
class GaitLimits:
    robot: str = field("talos", "robot name")
    max_forward_step_m: float = field(0.2, "largest forward step, every posture [m]")
    max_backward_step_m: float = field(0.0, "largest backward step, every posture [m] (0 = not supported)")
    max_side_step_m: float = field(0.1, "largest side step, every posture [m]")
    max_turn_step_rad: float = field(0.2, "largest foot yaw change per step, every posture [rad]")
    nominal_feet_spread_m: float = field(0.17, "distance between the sole centres standing [m]")
    min_feet_spread_m: float = field(0.10, "closest the sole centres may come (the walker refuses less) [m]")
    safety_factor: float = field(0.8, "limits = this x the largest size walked reliably")
    sway_margin_m: float = field(0.01, "margin already added to every sway value [m]")
    limits_by_posture: dict[str, StepLimits] = field(dict, "step limits per posture (standard, ducked, "
                                                           "twisted_folded)")
    max_forward_step_by_waist: tuple[tuple[float, float], ...] = field(
        (), "[waist height m, largest forward step m] pairs from the walker's kinematic check (after the safety "
            "factor); between them linear, outside clamped")
    sway: dict[str, dict[str, SwayEnvelope]] = field(dict, "sway per step type, then per posture")

    def __post_init__(self):
        for name in ("max_forward_step_m", "max_backward_step_m", "max_side_step_m", "max_turn_step_rad"):
            v = getattr(self, name)
            check(0 <= v <= 3.15, name, "a non-negative size (m or rad)", v)
        prev = -1.0
        for k, pair in enumerate(self.max_forward_step_by_waist):
            check(pair[0] > prev and 0 <= pair[1] <= 1.0, f"max_forward_step_by_waist[{k}]",
                  "[waist height m, step m] pairs, waist heights increasing, steps in [0, 1] m", list(pair))
            prev = pair[0]
        check(0 < self.min_feet_spread_m <= self.nominal_feet_spread_m, "min_feet_spread_m",
              "0 < min_feet_spread_m <= nominal_feet_spread_m", self.min_feet_spread_m)
        check(0 < self.safety_factor <= 1, "safety_factor", "a fraction in (0, 1]", self.safety_factor)
        check(self.sway_margin_m >= 0, "sway_margin_m", "a non-negative distance [m]", self.sway_margin_m)
        check(set(self.limits_by_posture) <= set(POSTURES), "limits_by_posture",
              f"postures from {list(POSTURES)}", sorted(self.limits_by_posture))
        check(set(self.sway) <= set(STEP_TYPES), "sway", f"step types from {list(STEP_TYPES)}", sorted(self.sway))
        for kind, per in self.sway.items():
            check(set(per) <= set(POSTURES), f"sway.{kind}", f"postures from {list(POSTURES)}", sorted(per))
        for p, lim in self.limits_by_posture.items():
            for name in ("max_forward_step_m", "max_backward_step_m", "max_side_step_m", "max_turn_step_rad"):
                check(getattr(self, name) <= getattr(lim, name) + 1e-9, name,
                      f"at most limits_by_posture.{p}.{name} ({getattr(lim, name)}): the top level holds for "
                      "every posture", getattr(self, name))

    def limits_for(self, posture: str) -> StepLimits:
        """Step limits of ``posture`` (the top-level ones where the file has none for it)."""
        if posture in self.limits_by_posture:
            return self.limits_by_posture[posture]
        return StepLimits(waist_height_m=self.limits_by_posture.get("standard", StepLimits()).waist_height_m,
                          max_forward_step_m=self.max_forward_step_m, max_backward_step_m=self.max_backward_step_m,
                          max_side_step_m=self.max_side_step_m, max_turn_step_rad=self.max_turn_step_rad)

    def max_forward_step_at(self, waist_height_m: float) -> float:
        """Largest forward step [m] at a waist height: the kinematic table (interpolated), capped by
        the standard posture's measured limit (or the top-level one without a table)."""
        import numpy as np

        cap = self.limits_by_posture["standard"].max_forward_step_m if "standard" in self.limits_by_posture \
            else self.max_forward_step_m
        if not self.max_forward_step_by_waist:
            return self.max_forward_step_m
        z, v = np.asarray(self.max_forward_step_by_waist, float).T
        return float(min(cap, np.interp(waist_height_m, z, v)))

    def sway_for(self, step_type: str, posture: str) -> SwayEnvelope:
        """Sway of ``step_type`` in ``posture``; the largest over the measured postures if that one
        was not measured; ConfigError if the step type was not measured at all."""
        if step_type not in STEP_TYPES:
            raise ConfigError(f"gait: step type {step_type!r}: expected one of {list(STEP_TYPES)}")
        per = self.sway.get(step_type)
        if not per:
            raise ConfigError(f"gait ({self.robot}): sway: no measurement for step type {step_type!r}")
        if posture in per:
            return per[posture]
        vals = list(per.values())
        return SwayEnvelope(**{f: max(getattr(v, f) for v in vals) for f in SwayEnvelope.__dataclass_fields__})

    def lateral_margin_m(self, posture: str, part: str = "body") -> tuple[float, float]:
        """(left, right) sway [m] of ``part`` ('body' or 'pelvis') over every measured step type."""
        kinds = [k for k in STEP_TYPES if self.sway.get(k)]
        env = [self.sway_for(k, posture) for k in kinds]
        return (max((getattr(e, f"{part}_left_m") for e in env), default=0.0),
                max((getattr(e, f"{part}_right_m") for e in env), default=0.0))


BODY_STEP_TYPES = ("forward", "backward", "turn")  # the steps a body image's sway covers (side steps sway more)


def class_sway_m(gait: GaitLimits, waist_height_m: float, narrowing: float,
                 step_types: tuple[str, ...] = BODY_STEP_TYPES) -> tuple[float, float, float]:
    """(left, right, along the heading either way) upper-body sway [m] of a posture class, the
    largest over ``step_types``: measured at the standard, ducked and twisted-folded postures,
    bilinear in the waist height (standard .. ducked waist) and in ``narrowing`` (0 = standard
    width posture .. 1 = the narrowest, twisted and folded); the corner not measured (ducked and
    folded) takes the larger of the two measured ones per side."""
    def corner(posture: str) -> tuple[float, float, float]:
        env = [gait.sway_for(k, posture) for k in step_types if gait.sway.get(k)]
        if not env:
            raise ConfigError(f"gait ({gait.robot}): sway: none of the step types {list(step_types)} measured")
        return (max(e.body_left_m for e in env), max(e.body_right_m for e in env),
                max(max(e.body_forward_m, e.body_back_m) for e in env))

    h_std = gait.limits_for("standard").waist_height_m
    h_duck = gait.limits_for("ducked").waist_height_m
    a = min(max((h_std - waist_height_m) / (h_std - h_duck), 0.0), 1.0) if h_std > h_duck else 0.0
    b = min(max(float(narrowing), 0.0), 1.0)
    std, duck, fold = corner("standard"), corner("ducked"), corner("twisted_folded")
    both = tuple(max(d, f) for d, f in zip(duck, fold))
    return tuple(round((1 - b) * ((1 - a) * s + a * d) + b * ((1 - a) * f + a * df), 6)
                 for s, d, f, df in zip(std, duck, fold, both))


def gait_path(robot_name: str) -> Path:
    from .config import CONFIG_DIR

    return Path(CONFIG_DIR) / "robots" / f"{robot_name}_gait.yaml"


def gait_from_dict(data: dict, source: str = "<gait>") -> GaitLimits:
    return from_dict(GaitLimits, data, source=source)


def load_gait(robot_name: str = "talos", path: str | Path | None = None) -> GaitLimits:
    """``configs/robots/<robot>_gait.yaml`` (or ``path``) -> validated :class:`GaitLimits`."""
    p = Path(path) if path is not None else gait_path(robot_name)
    if not p.is_file():
        raise ConfigError(f"{p}: no gait file for robot {robot_name!r}; measure one with "
                          "`.venv/bin/python benchmarks/gait.py --write`")
    g = gait_from_dict(load_yaml(p), str(p))
    if path is None and g.robot != robot_name:
        raise ConfigError(f"{p}: robot: expected {robot_name!r}, got {g.robot!r}")
    return g
