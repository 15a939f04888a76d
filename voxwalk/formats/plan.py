"""``plan.json``: step information from the planner to the walking pattern generator.

Schema (version 2; all lengths in metres, angles in radians, durations in seconds, world frame
x forward / y left / z up)::

    {
      "format": "voxwalk-plan", "version": 2,
      "robot": "talos",
      "start": {"x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0},       # feet centre at the start
      "initial_waist_height_m": 1.019,
      "steps": [
        {
          "index": 0,
          "swing_foot": "left" | "right",                          # the foot that moves
          "foot": {"x_m": .., "y_m": .., "yaw_rad": ..},           # where the swing foot lands
          "single_support_s": 0.8, "double_support_s": 0.2,
          "waist_height_m": 1.01,      # base (pelvis) height above the floor during this step
          "torso_yaw_rad": 0.0,        # waist twist
          "torso_pitch_rad": 0.0,
          "arms": "standard" | "folded",
          "neck_pitch_rad": 0.13,      # view-direction control, eq. (8)-(10), positive = down
          "step_length_m": 0.2,
          # planner's evidence (optional for hand-written walk specs):
          "free_height_m": 1.5, "free_width_m": 1.0,
          "robot_height_m": 1.45, "robot_width_m": 0.72,
          # version 2, navigation planner's evidence (optional):
          "posture_class": 3,          # index into the body model's posture ladder
          "body_clearance_m": 0.04     # least free height above the posed body (margins included)
        }, ...
      ],
      "stop": null | {"x_m": .., "y_m": .., "kind": "blocked", "reason": ".."},  # where and why it ends
      # version 2, optional: the goal and the searched path of body poses (feet centre, heading)
      "goal": null | {"x_m": .., "y_m": .., "yaw_rad": null | ..},
      "path": [[x_m, y_m, yaw_rad], ...]
    }

``stop.kind`` is one of :class:`StopKind` (version 1 files, without it, read as ``blocked``). The
step list ends with a closing step that brings the feet together. Readers accept versions 1 and 2
and refuse any other.
"""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..errors import VoxwalkError
from .atomic import atomic_write_json, read_json

PLAN_FORMAT = "voxwalk-plan"
PLAN_VERSION = 2
PLAN_VERSIONS_READ = (1, 2)


class StopKind(str, enum.Enum):
    """Why a plan or a run ends (``stop.kind`` in plan.json and summary.json)."""

    GOAL_REACHED = "goal_reached"          # feet centre within tolerance of the goal
    BLOCKED = "blocked"                    # occupied space no posture of the robot fits through
    NO_PATH = "no_path"                    # no path to the goal, even through unobserved space
    UNOBSERVED = "unobserved"              # the next steps need space not observed yet (look there)
    UNOBSERVABLE = "unobservable"          # ... and looking did not observe it
    UNREACHABLE_GOAL = "unreachable_goal"  # the goal itself is inside an obstacle / outside the map
    KINEMATICS = "kinematics"              # the legs cannot follow (step or posture limits)
    FELL = "fell"                          # the simulated robot fell
    MAX_STEPS = "max_steps"                # a step or view budget ran out


@dataclass(frozen=True)
class Pose2D:
    x_m: float
    y_m: float
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class Step:
    index: int
    swing_foot: Literal["left", "right"]
    foot: Pose2D
    single_support_s: float
    double_support_s: float
    waist_height_m: float
    torso_yaw_rad: float = 0.0
    torso_pitch_rad: float = 0.0
    arms: Literal["standard", "folded"] = "standard"
    neck_pitch_rad: float = 0.0
    step_length_m: float = 0.0
    free_height_m: float | None = None
    free_width_m: float | None = None
    robot_height_m: float | None = None
    robot_width_m: float | None = None
    posture_class: int | None = None
    body_clearance_m: float | None = None


@dataclass(frozen=True)
class Stop:
    x_m: float
    reason: str
    kind: StopKind = StopKind.BLOCKED
    y_m: float | None = None

    def to_json(self) -> dict:
        return {"x_m": self.x_m, "y_m": self.y_m, "kind": StopKind(self.kind).value, "reason": self.reason}


@dataclass(frozen=True)
class Plan:
    robot: str
    start: Pose2D
    initial_waist_height_m: float
    steps: tuple[Step, ...]
    stop: Stop | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # free-form provenance (map, config)

    def to_json(self) -> dict:
        d = {"format": PLAN_FORMAT, "version": PLAN_VERSION, "robot": self.robot,
             "start": asdict(self.start), "initial_waist_height_m": self.initial_waist_height_m,
             "steps": [asdict(s) for s in self.steps], "stop": self.stop.to_json() if self.stop else None}
        d.update(self.extra)
        return d

    def save(self, path: str | Path) -> Path:
        return atomic_write_json(path, self.to_json())


_STEP_REQUIRED = ("index", "swing_foot", "foot", "single_support_s", "double_support_s", "waist_height_m")


def _pose(d: Any, where: str) -> Pose2D:
    if not isinstance(d, dict) or "x_m" not in d or "y_m" not in d:
        raise VoxwalkError(f"{where}: expected an object with x_m, y_m (and yaw_rad)")
    try:
        return Pose2D(float(d["x_m"]), float(d["y_m"]), float(d.get("yaw_rad", 0.0)))
    except (TypeError, ValueError):
        raise VoxwalkError(f"{where}: x_m, y_m, yaw_rad must be numbers") from None


def plan_from_json(data: Any, source: str = "plan.json") -> Plan:
    """Validate and convert a plan.json object; errors name the file and the step."""
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise VoxwalkError(f"{source}: format: expected {PLAN_FORMAT!r}")
    if data.get("version") not in PLAN_VERSIONS_READ:
        raise VoxwalkError(f"{source}: version: expected one of {list(PLAN_VERSIONS_READ)}, got {data.get('version')!r}")
    steps_in = data.get("steps")
    if not isinstance(steps_in, list):
        raise VoxwalkError(f"{source}: steps: expected a list")
    names = {f for f in Step.__dataclass_fields__}
    steps = []
    for k, s in enumerate(steps_in):
        where = f"{source}: steps[{k}]"
        if not isinstance(s, dict):
            raise VoxwalkError(f"{where}: expected an object")
        missing = [f for f in _STEP_REQUIRED if f not in s]
        if missing:
            raise VoxwalkError(f"{where}: missing {missing[0]!r}")
        unknown = [f for f in s if f not in names]
        if unknown:
            raise VoxwalkError(f"{where}: unknown key {unknown[0]!r}")
        if s["swing_foot"] not in ("left", "right"):
            raise VoxwalkError(f"{where}.swing_foot: expected 'left' or 'right', got {s['swing_foot']!r}")
        if s.get("arms", "standard") not in ("standard", "folded"):
            raise VoxwalkError(f"{where}.arms: expected 'standard' or 'folded', got {s['arms']!r}")
        kw = dict(s)
        kw["foot"] = _pose(s["foot"], f"{where}.foot")
        try:
            for f in ("single_support_s", "double_support_s", "waist_height_m", "torso_yaw_rad",
                      "torso_pitch_rad", "neck_pitch_rad", "step_length_m"):
                if f in kw:
                    kw[f] = float(kw[f])
        except (TypeError, ValueError):
            raise VoxwalkError(f"{where}: {f}: expected a number, got {kw[f]!r}") from None
        if kw["single_support_s"] <= 0 or kw["double_support_s"] < 0:
            raise VoxwalkError(f"{where}: expected single_support_s > 0 and double_support_s >= 0")
        if kw["waist_height_m"] <= 0:
            raise VoxwalkError(f"{where}.waist_height_m: expected a positive height, got {kw['waist_height_m']}")
        steps.append(Step(**kw))
    stop = data.get("stop")
    if stop is not None:
        if not isinstance(stop, dict) or "x_m" not in stop or "reason" not in stop:
            raise VoxwalkError(f"{source}: stop: expected null or an object with x_m and reason")
        try:
            kind = StopKind(stop.get("kind", StopKind.BLOCKED.value))
        except ValueError:
            raise VoxwalkError(f"{source}: stop.kind: expected one of {[k.value for k in StopKind]}, "
                               f"got {stop.get('kind')!r}") from None
        try:
            y = stop.get("y_m")
            stop = Stop(float(stop["x_m"]), str(stop["reason"]), kind, None if y is None else float(y))
        except (TypeError, ValueError):
            raise VoxwalkError(f"{source}: stop.x_m / stop.y_m: expected numbers") from None
    known = {"format", "version", "robot", "start", "initial_waist_height_m", "steps", "stop"}
    return Plan(robot=str(data.get("robot", "")), start=_pose(data.get("start", {"x_m": 0, "y_m": 0}), f"{source}: start"),
                initial_waist_height_m=float(data.get("initial_waist_height_m", 0.0)), steps=tuple(steps),
                stop=stop, extra={k: v for k, v in data.items() if k not in known})


def load_plan(path: str | Path) -> Plan:
    return plan_from_json(read_json(path, "plan file"), str(path))
