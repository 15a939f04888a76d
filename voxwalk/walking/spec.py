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
from ..formats.plan import Plan, Pose2D, Step
from ..robot.config import RobotConfig
from ..robot.model import load_model

SPEC_FORMAT = "voxwalk-walk-spec"
_SPEC_KEYS = {"format", "robot", "step_length_m", "single_support_s", "double_support_s", "first_foot",
              "max_height_change_m",
              "segments", "arm_motion", "walk", "start", "description"}
_SEG_KEYS = {"distance_m", "steps", "step_length_m", "waist_height_m", "waist_drop_m", "torso_yaw_rad", "torso_pitch_rad", "arms",
             "neck_pitch_rad"}


def spec_to_plan(spec: dict, robot_cfg: RobotConfig, source: str = "walk spec") -> Plan:
    if not isinstance(spec, dict) or spec.get("format") != SPEC_FORMAT:
        raise VoxwalkError(f"{source}: format: expected {SPEC_FORMAT!r}")
    unknown = set(spec) - _SPEC_KEYS
    if unknown:
        raise VoxwalkError(f"{source}: unknown key {sorted(unknown)[0]!r}; expected one of {sorted(_SPEC_KEYS)}")
    model = load_model(robot_cfg)
    q0 = model.standard_q()
    z_std = float(q0[2])
    lf = model.frame_pose(q0, robot_cfg.left_sole_frame)[:3, 3]
    half_w = abs(float(lf[1]))
    step = float(spec.get("step_length_m", 0.2))
    ss = float(spec.get("single_support_s", 0.8))
    ds = float(spec.get("double_support_s", 0.2))
    if not (0 < step <= 0.5):
        raise VoxwalkError(f"{source}: step_length_m: expected a length in (0, 0.5] m, got {step}")
    dz_max = float(spec.get("max_height_change_m", 0.10))
    if dz_max <= 0:
        raise VoxwalkError(f"{source}: max_height_change_m: expected a positive height per step, got {dz_max}")
    side = spec.get("first_foot", "left")
    if side not in ("left", "right"):
        raise VoxwalkError(f"{source}: first_foot: expected 'left' or 'right', got {side!r}")
    st = spec.get("start", {}) or {}
    x0, y0, yaw0 = float(st.get("x_m", 0.0)), float(st.get("y_m", 0.0)), float(st.get("yaw_rad", 0.0))
    segs = spec.get("segments") or [{"distance_m": 1.0}]
    if not isinstance(segs, list):
        raise VoxwalkError(f"{source}: segments: expected a list")
    c, s = math.cos(yaw0), math.sin(yaw0)
    fwd, left = np.array([c, s]), np.array([-s, c])
    o = np.array([x0, y0])
    steps: list[Step] = []
    x = 0.0
    last = None
    z_cur = z_std
    for i, seg in enumerate(segs):
        where = f"{source}: segments[{i}]"
        if not isinstance(seg, dict) or set(seg) - _SEG_KEYS:
            raise VoxwalkError(f"{where}: expected a mapping with keys from {sorted(_SEG_KEYS)}")
        if "waist_height_m" in seg and "waist_drop_m" in seg:
            raise VoxwalkError(f"{where}: give waist_height_m or waist_drop_m, not both")
        z = float(seg.get("waist_height_m", z_std - float(seg.get("waist_drop_m", 0.0))))
        seg_step = float(seg.get("step_length_m", step))
        if not (0 < seg_step <= 0.5):
            raise VoxwalkError(f"{where}.step_length_m: expected a length in (0, 0.5] m, got {seg_step}")
        n = int(seg["steps"]) if "steps" in seg else int(math.ceil(float(seg.get("distance_m", 1.0)) / seg_step - 1e-9))
        arms = seg.get("arms", "standard")
        if arms not in ("standard", "folded"):
            raise VoxwalkError(f"{where}.arms: expected 'standard' or 'folded', got {arms!r}")
        kw = dict(waist_height_m=z, torso_yaw_rad=float(seg.get("torso_yaw_rad", 0.0)),
                  torso_pitch_rad=float(seg.get("torso_pitch_rad", 0.0)), arms=arms,
                  neck_pitch_rad=float(seg.get("neck_pitch_rad", 0.0)))
        for _ in range(n):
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
        return load_plan(path), {}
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
    return str(r) if r else None
