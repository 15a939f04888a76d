"""Simple walk specs (YAML) -> the same :class:`~voxwalk.formats.plan.Plan` as plan.json.

A spec walks straight ahead in segments; each segment sets the waist height, twist and arms
for the steps it contains (changes blend over one step, as in the pattern generator)::

    format: voxwalk-walk-spec
    robot: talos
    step_length_m: 0.2          # advance between consecutive footholds (the swing foot moves 2x this)
    single_support_s: 0.8
    double_support_s: 0.2
    first_foot: left
    max_height_change_m: 0.10   # larger waist changes ramp over several steps
    segments:
      - {distance_m: 1.0}                              # standard posture
      - {distance_m: 1.0, waist_drop_m: 0.25}          # ducking: waist 25 cm lower
      - {distance_m: 1.0, torso_yaw_rad: 0.6, arms: folded}
    arm_motion: {start_s: 3.0, duration_s: 5.0, offsets_rad: {arm_right_2_joint: -1.4}}
    walk: {compensation: false}                        # WalkConfig overrides (optional)

The last step brings the feet together. ``arm_motion`` goes into ``Plan.extra``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..config import load_yaml
from ..errors import VoxwalkError
from ..formats.plan import (MAX_ANGLE_RAD, MAX_COORDINATE_M, MAX_STEPS, MAX_WAIST_HEIGHT_M, MAX_WALK_DURATION_S,
                            Plan, Pose2D, Step, check_phase_durations, check_plan_bounds, read_number)
from ..robot.config import RobotConfig
from ..robot.model import load_model

SPEC_FORMAT = "voxwalk-walk-spec"
_SPEC_KEYS = {"format", "robot", "step_length_m", "single_support_s", "double_support_s", "first_foot",
              "max_height_change_m",
              "segments", "arm_motion", "walk", "start", "description"}
_SEG_KEYS = {"distance_m", "steps", "step_length_m", "waist_height_m", "waist_drop_m", "torso_yaw_rad", "torso_pitch_rad", "arms",
             "neck_pitch_rad"}


def _int(d: dict, key: str, where: str, lo: int, hi: int) -> int:
    v = d[key]
    if isinstance(v, float) and v.is_integer() and math.isfinite(v):
        v = int(v)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise VoxwalkError(f"{where}.{key}: expected an integer in [{lo}, {hi}], got {d[key]!r}")
    return v


def check_arm_motion(d, where: str) -> None:
    """``arm_motion`` of a walk spec or plan.json: finite times within the walk bound, finite offsets."""
    if d is None:
        return
    if not isinstance(d, dict) or set(d) != {"start_s", "duration_s", "offsets_rad"}:
        raise VoxwalkError(f"{where}: expected a mapping with start_s, duration_s and offsets_rad (joint -> rad)")
    read_number(d, "start_s", where, 0.0, MAX_WALK_DURATION_S, unit="s")
    read_number(d, "duration_s", where, 0.0, MAX_WALK_DURATION_S, unit="s")
    offs = d["offsets_rad"]
    if not isinstance(offs, dict) or not all(isinstance(k, str) for k in offs):
        raise VoxwalkError(f"{where}.offsets_rad: expected a mapping of joint names to angles [rad]")
    for k in offs:
        read_number(offs, k, f"{where}.offsets_rad", -MAX_ANGLE_RAD, MAX_ANGLE_RAD, unit="rad")


def _check_spec(spec: dict, source: str) -> dict:
    """Every number of a walk spec checked (finite, in range, bounded work) before any model load."""
    if not isinstance(spec, dict) or spec.get("format") != SPEC_FORMAT:
        raise VoxwalkError(f"{source}: format: expected {SPEC_FORMAT!r}")
    unknown = set(spec) - _SPEC_KEYS
    if unknown:
        raise VoxwalkError(f"{source}: unknown key {sorted(unknown)[0]!r}; expected one of {sorted(_SPEC_KEYS)}")
    w = f"{source}:"
    out = {
        "step": read_number(spec, "step_length_m", w, 0.0, 0.5, lo_open=True, default=0.2, unit="m"),
        "dz_max": read_number(spec, "max_height_change_m", w, 0.0, 1.0, lo_open=True, default=0.10, unit="m"),
    }
    out["ss"], out["ds"] = check_phase_durations(spec.get("single_support_s", 0.8), spec.get("double_support_s", 0.2),
                                                 source)
    side = spec.get("first_foot", "left")
    if side not in ("left", "right"):
        raise VoxwalkError(f"{source}: first_foot: expected 'left' or 'right', got {side!r}")
    out["side"] = side
    check_arm_motion(spec.get("arm_motion"), f"{source}: arm_motion")
    robot = spec.get("robot")
    if robot is not None and not isinstance(robot, str):
        raise VoxwalkError(f"{source}: robot: expected a robot name (string), got {robot!r}")
    st = spec.get("start", {}) or {}
    if not isinstance(st, dict) or set(st) - {"x_m", "y_m", "yaw_rad"}:
        raise VoxwalkError(f"{source}: start: expected a mapping with x_m, y_m, yaw_rad")
    c, a = MAX_COORDINATE_M, MAX_ANGLE_RAD
    out["start"] = (read_number(st, "x_m", f"{source}: start", -c, c, default=0.0, unit="m"),
                    read_number(st, "y_m", f"{source}: start", -c, c, default=0.0, unit="m"),
                    read_number(st, "yaw_rad", f"{source}: start", -a, a, default=0.0, unit="rad"))
    segs = spec.get("segments") or [{"distance_m": 1.0}]
    if not isinstance(segs, list):
        raise VoxwalkError(f"{source}: segments: expected a list")
    checked, total = [], 0
    for i, seg in enumerate(segs):
        where = f"{source}: segments[{i}]"
        if not isinstance(seg, dict) or set(seg) - _SEG_KEYS:
            raise VoxwalkError(f"{where}: expected a mapping with keys from {sorted(_SEG_KEYS)}")
        if "waist_height_m" in seg and "waist_drop_m" in seg:
            raise VoxwalkError(f"{where}: give waist_height_m or waist_drop_m, not both")
        seg_step = read_number(seg, "step_length_m", where, 0.0, 0.5, lo_open=True, default=out["step"], unit="m")
        if "steps" in seg:
            n = _int(seg, "steps", where, 0, MAX_STEPS)
        else:
            dist = read_number(seg, "distance_m", where, 0.0, MAX_STEPS * 0.5, default=1.0, unit="m")
            n = int(math.ceil(dist / seg_step - 1e-9))
        total += n
        if total + 1 > MAX_STEPS:
            raise VoxwalkError(f"{where}: expected at most {MAX_STEPS} steps in the whole spec, got {total + 1}")
        arms = seg.get("arms", "standard")
        if arms not in ("standard", "folded"):
            raise VoxwalkError(f"{where}.arms: expected 'standard' or 'folded', got {arms!r}")
        checked.append({
            "n": n, "step": seg_step, "arms": arms,
            "waist_height_m": read_number(seg, "waist_height_m", where, 0.0, MAX_WAIST_HEIGHT_M, lo_open=True,
                                          default=None, unit="m"),
            "waist_drop_m": read_number(seg, "waist_drop_m", where, -1.0, MAX_WAIST_HEIGHT_M, default=0.0, unit="m"),
            "torso_yaw_rad": read_number(seg, "torso_yaw_rad", where, -a, a, default=0.0, unit="rad"),
            "torso_pitch_rad": read_number(seg, "torso_pitch_rad", where, -a, a, default=0.0, unit="rad"),
            "neck_pitch_rad": read_number(seg, "neck_pitch_rad", where, -a, a, default=0.0, unit="rad")})
    if (total + 1) * (out["ss"] + out["ds"]) > MAX_WALK_DURATION_S:
        raise VoxwalkError(f"{source}: expected a walk of at most {MAX_WALK_DURATION_S:g} s, got "
                           f"{(total + 1) * (out['ss'] + out['ds']):g} s ({total + 1} steps)")
    out["segments"] = checked
    return out


def spec_to_plan(spec: dict, robot_cfg: RobotConfig, source: str = "walk spec") -> Plan:
    """A walk spec -> Plan; every value is checked (:func:`_check_spec`) before the robot model loads."""
    v = _check_spec(spec, source)
    model = load_model(robot_cfg)
    q0 = model.standard_q()
    z_std = float(q0[2])
    lf = model.frame_pose(q0, robot_cfg.left_sole_frame)[:3, 3]
    half_w = abs(float(lf[1]))
    ss, ds, dz_max, side = v["ss"], v["ds"], v["dz_max"], v["side"]
    x0, y0, yaw0 = v["start"]
    c, s = math.cos(yaw0), math.sin(yaw0)
    fwd, left = np.array([c, s]), np.array([-s, c])
    o = np.array([x0, y0])
    steps: list[Step] = []
    x = 0.0
    last = None
    z_cur = z_std
    for i, seg in enumerate(v["segments"]):
        z = seg["waist_height_m"] if seg["waist_height_m"] is not None else z_std - seg["waist_drop_m"]
        if not 0 < z <= MAX_WAIST_HEIGHT_M:
            raise VoxwalkError(f"{source}: segments[{i}].waist_drop_m: expected a waist height in (0, "
                               f"{MAX_WAIST_HEIGHT_M:g}] m ({z_std:.3f} m standard), got {z:g} m")
        seg_step = seg["step"]
        kw = dict(waist_height_m=z, torso_yaw_rad=seg["torso_yaw_rad"], torso_pitch_rad=seg["torso_pitch_rad"],
                  arms=seg["arms"], neck_pitch_rad=seg["neck_pitch_rad"])
        for _ in range(seg["n"]):
            z_cur = z_cur + float(np.clip(z - z_cur, -dz_max, dz_max))  # ramp large height changes
            kw = dict(kw, waist_height_m=z_cur)
            x += seg_step
            lat = half_w if side == "left" else -half_w
            p = o + fwd * x + left * lat
            steps.append(Step(index=len(steps), swing_foot=side, foot=Pose2D(float(p[0]), float(p[1]), yaw0),
                              single_support_s=ss, double_support_s=ds, step_length_m=seg_step, **kw))
            side = "right" if side == "left" else "left"
            last = kw
    if last is not None:  # closing step: bring the feet together
        lat = half_w if side == "left" else -half_w
        p = o + fwd * x + left * lat
        steps.append(Step(index=len(steps), swing_foot=side, foot=Pose2D(float(p[0]), float(p[1]), yaw0),
                          single_support_s=ss, double_support_s=ds, step_length_m=0.0, **last))
    check_plan_bounds(steps, source)
    extra = {}
    if spec.get("arm_motion") is not None:
        extra["arm_motion"] = spec["arm_motion"]
    return Plan(robot=str(spec.get("robot", robot_cfg.name)), start=Pose2D(x0, y0, yaw0),
                initial_waist_height_m=z_std, steps=tuple(steps), extra=extra)


def load_walk_input(path: str | Path, robot_cfg: RobotConfig) -> tuple[Plan, dict]:
    """plan.json or a walk spec YAML -> (Plan, WalkConfig overrides from the spec)."""
    from ..formats.plan import load_plan

    path = Path(path)
    if path.suffix == ".json":
        plan = load_plan(path)
        check_arm_motion(plan.extra.get("arm_motion"), f"{path}: arm_motion")
        return plan, {}
    if not path.is_file():
        raise VoxwalkError(f"{path}: no such walk spec or plan file")
    spec = load_yaml(path)
    overrides = spec.get("walk") or {}
    if not isinstance(overrides, dict):
        raise VoxwalkError(f"{path}: walk: expected a mapping of walk config overrides")
    return spec_to_plan(spec, robot_cfg, str(path)), overrides


def peek_robot(path: str | Path) -> str | None:
    """The robot named in a plan.json or walk spec (None if the file does not say)."""
    import json

    path = Path(path)
    try:
        if path.suffix == ".json":
            d = json.loads(path.read_text())
        else:
            d = load_yaml(path)
    except Exception:
        return None  # the loader proper reports the error
    r = d.get("robot") if isinstance(d, dict) else None
    return r if isinstance(r, str) and r else None
