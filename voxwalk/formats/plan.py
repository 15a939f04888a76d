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
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..config import FieldError, check_number
from ..errors import VoxwalkError
from .atomic import atomic_write_json, read_json

PLAN_FORMAT = "voxwalk-plan"
PLAN_VERSION = 2
PLAN_VERSIONS_READ = (1, 2)
_MISSING = object()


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


FINAL_STOP_KINDS = frozenset({StopKind.NO_PATH, StopKind.UNREACHABLE_GOAL})  # looking again cannot change them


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

# Bounds on work shared by plan.json and walk specs (voxwalk.walking.spec): both become the same
# Plan, so both are refused the same way before the pattern generator runs.
MAX_STEPS = 2000                 # steps in one plan (a 0.2 m step: 400 m)
MAX_SINGLE_SUPPORT_S = 10.0      # one single-support phase [s]
MAX_DOUBLE_SUPPORT_S = 10.0      # one double-support phase [s]
MAX_WALK_DURATION_S = 3600.0     # sum of all phases [s]
MAX_COORDINATE_M = 1.0e4         # |x|, |y| of poses [m]
MAX_ANGLE_RAD = 2 * math.pi      # |yaw|, |twist|, |pitch| [rad]
MAX_WAIST_HEIGHT_M = 5.0         # waist (base) height above the floor [m]
MAX_STEP_LENGTH_M = 2.0          # step_length_m of one step [m]
MAX_POSTURE_CLASS = 1000         # posture_class: an index into the body model's posture ladder
MAX_PATH_POSES = 1_000_000       # poses in a version 2 plan's searched path


def read_number(d: dict, key: str, where: str, lo: float | None = None, hi: float | None = None, *,
                default: Any = _MISSING, lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """``d[key]`` as a finite float in [lo, hi]; a one-line VoxwalkError ``where.key: expected ...``.

    ``default`` is used when the key is absent (a present ``null`` is refused unless the default
    is None, in which case None is returned)."""
    if key not in d:
        if default is _MISSING:
            raise VoxwalkError(f"{where}: missing {key!r}")
        return default
    value = d[key]
    if value is None and default is None:
        return None
    try:
        return check_number(value, key, lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit)
    except FieldError as e:
        label = f"{where} {key}" if where.endswith(":") else f"{where}.{key}"
        raise VoxwalkError(f"{label}: expected {e.expected}, got {value!r}") from None


def check_phase_durations(single_support_s: Any, double_support_s: Any, where: str) -> tuple[float, float]:
    """The one validator of a step's timing, for plan.json steps and walk specs alike."""
    d = {"single_support_s": single_support_s, "double_support_s": double_support_s}
    ss = read_number(d, "single_support_s", where, 0.0, MAX_SINGLE_SUPPORT_S, lo_open=True, unit="s")
    ds = read_number(d, "double_support_s", where, 0.0, MAX_DOUBLE_SUPPORT_S, unit="s")
    return ss, ds


def check_plan_bounds(steps: Any, source: str) -> None:
    """Step count and total duration within MAX_STEPS and MAX_WALK_DURATION_S."""
    if len(steps) > MAX_STEPS:
        raise VoxwalkError(f"{source}: steps: expected at most {MAX_STEPS} steps, got {len(steps)}")
    total = sum(st.single_support_s + st.double_support_s for st in steps)
    if total > MAX_WALK_DURATION_S:
        raise VoxwalkError(f"{source}: steps: expected a walk of at most {MAX_WALK_DURATION_S:g} s, got {total:g} s")


def _pose(d: Any, where: str) -> Pose2D:
    if not isinstance(d, dict) or "x_m" not in d or "y_m" not in d:
        raise VoxwalkError(f"{where}: expected an object with x_m, y_m (and yaw_rad)")
    unknown = [k for k in d if k not in ("x_m", "y_m", "yaw_rad")]
    if unknown:
        raise VoxwalkError(f"{where}: unknown key {unknown[0]!r}; expected x_m, y_m, yaw_rad")
    c = MAX_COORDINATE_M
    return Pose2D(read_number(d, "x_m", where, -c, c, unit="m"), read_number(d, "y_m", where, -c, c, unit="m"),
                  read_number(d, "yaw_rad", where, -MAX_ANGLE_RAD, MAX_ANGLE_RAD, default=0.0, unit="rad"))


def _step(s: Any, k: int, source: str, names: set) -> Step:
    where = f"{source}: steps[{k}]"
    if not isinstance(s, dict):
        raise VoxwalkError(f"{where}: expected an object, got {type(s).__name__}")
    missing = [f for f in _STEP_REQUIRED if f not in s]
    if missing:
        raise VoxwalkError(f"{where}: missing {missing[0]!r}")
    unknown = [f for f in s if f not in names]
    if unknown:
        raise VoxwalkError(f"{where}: unknown key {unknown[0]!r}")
    idx = s["index"]
    if isinstance(idx, bool) or not isinstance(idx, int) or not 0 <= idx <= 10 * MAX_STEPS:
        raise VoxwalkError(f"{where}.index: expected an integer in [0, {10 * MAX_STEPS}], got {idx!r}")
    if s["swing_foot"] not in ("left", "right"):
        raise VoxwalkError(f"{where}.swing_foot: expected 'left' or 'right', got {s['swing_foot']!r}")
    if s.get("arms", "standard") not in ("standard", "folded"):
        raise VoxwalkError(f"{where}.arms: expected 'standard' or 'folded', got {s['arms']!r}")
    ss, ds = check_phase_durations(s["single_support_s"], s["double_support_s"], where)
    a, c = MAX_ANGLE_RAD, MAX_COORDINATE_M
    kw = dict(index=idx, swing_foot=s["swing_foot"], arms=s.get("arms", "standard"),
              foot=_pose(s["foot"], f"{where}.foot"), single_support_s=ss, double_support_s=ds,
              waist_height_m=read_number(s, "waist_height_m", where, 0.0, MAX_WAIST_HEIGHT_M, lo_open=True, unit="m"),
              torso_yaw_rad=read_number(s, "torso_yaw_rad", where, -a, a, default=0.0, unit="rad"),
              torso_pitch_rad=read_number(s, "torso_pitch_rad", where, -a, a, default=0.0, unit="rad"),
              neck_pitch_rad=read_number(s, "neck_pitch_rad", where, -a, a, default=0.0, unit="rad"),
              step_length_m=read_number(s, "step_length_m", where, -MAX_STEP_LENGTH_M, MAX_STEP_LENGTH_M,
                                        default=0.0, unit="m"))
    for f in ("free_height_m", "free_width_m", "robot_height_m", "robot_width_m", "body_clearance_m"):
        kw[f] = read_number(s, f, where, -c, c, default=None, unit="m")
    pc = s.get("posture_class")
    if pc is not None and (isinstance(pc, bool) or not isinstance(pc, int) or not 0 <= pc <= MAX_POSTURE_CLASS):
        raise VoxwalkError(f"{where}.posture_class: expected null or an integer in [0, {MAX_POSTURE_CLASS}], got {pc!r}")
    kw["posture_class"] = pc
    return Step(**kw)


def _check_goal_path(data: dict, source: str) -> None:
    """Version 2's optional ``goal`` (null or x_m, y_m, yaw_rad null or a number) and ``path``
    (a list of [x_m, y_m, yaw_rad]); both stay in ``Plan.extra``."""
    c = MAX_COORDINATE_M
    goal = data.get("goal")
    if goal is not None:
        where = f"{source}: goal"
        if not isinstance(goal, dict) or "x_m" not in goal or "y_m" not in goal:
            raise VoxwalkError(f"{where}: expected null or an object with x_m, y_m (and yaw_rad)")
        unknown = [k for k in goal if k not in ("x_m", "y_m", "yaw_rad")]
        if unknown:
            raise VoxwalkError(f"{where}: unknown key {unknown[0]!r}; expected x_m, y_m, yaw_rad")
        read_number(goal, "x_m", where, -c, c, unit="m")
        read_number(goal, "y_m", where, -c, c, unit="m")
        read_number(goal, "yaw_rad", where, default=None, unit="rad")  # any finite heading (a scene's goal)
    path = data.get("path")
    if path is not None:
        if not isinstance(path, list) or len(path) > MAX_PATH_POSES:
            raise VoxwalkError(f"{source}: path: expected a list of at most {MAX_PATH_POSES} [x_m, y_m, yaw_rad]")
        for k, p in enumerate(path):
            if not isinstance(p, list) or len(p) != 3:
                raise VoxwalkError(f"{source}: path[{k}]: expected [x_m, y_m, yaw_rad], got {p!r}")
            for name, v, lim in zip(("x_m", "y_m", "yaw_rad"), p, (c, c, None)):  # the last yaw: the goal's
                read_number({name: v}, name, f"{source}: path[{k}]", None if lim is None else -lim, lim)


def plan_from_json(data: Any, source: str = "plan.json") -> Plan:
    """Validate and convert a plan.json object; errors name the file, the step and the key.

    Every number must be finite and in range (see the ``MAX_*`` bounds above), the step count and
    the total duration are bounded; nothing is silently converted. Versions 1 and 2 are read."""
    if not isinstance(data, dict):
        raise VoxwalkError(f"{source}: expected a JSON object at the top level, got {type(data).__name__}")
    if data.get("format") != PLAN_FORMAT:
        raise VoxwalkError(f"{source}: format: expected {PLAN_FORMAT!r}, got {data.get('format')!r}")
    version = data.get("version")
    if isinstance(version, bool) or version not in PLAN_VERSIONS_READ:
        raise VoxwalkError(f"{source}: version: expected one of {list(PLAN_VERSIONS_READ)}, got {version!r}")
    steps_in = data.get("steps")
    if not isinstance(steps_in, list):
        raise VoxwalkError(f"{source}: steps: expected a list, got {type(steps_in).__name__}")
    if len(steps_in) > MAX_STEPS:
        raise VoxwalkError(f"{source}: steps: expected at most {MAX_STEPS} steps, got {len(steps_in)}")
    names = set(Step.__dataclass_fields__)
    steps = tuple(_step(s, k, source, names) for k, s in enumerate(steps_in))
    check_plan_bounds(steps, source)
    stop = data.get("stop")
    if stop is not None:
        if not isinstance(stop, dict) or "x_m" not in stop or "reason" not in stop:
            raise VoxwalkError(f"{source}: stop: expected null or an object with x_m and reason")
        if not isinstance(stop["reason"], str):
            raise VoxwalkError(f"{source}: stop.reason: expected a string, got {stop['reason']!r}")
        kind = stop.get("kind", StopKind.BLOCKED.value)
        if not isinstance(kind, str) or kind not in StopKind._value2member_map_:
            raise VoxwalkError(f"{source}: stop.kind: expected one of {[k.value for k in StopKind]}, got {kind!r}")
        c = MAX_COORDINATE_M
        stop = Stop(read_number(stop, "x_m", f"{source}: stop", -c, c, unit="m"), stop["reason"], StopKind(kind),
                    read_number(stop, "y_m", f"{source}: stop", -c, c, default=None, unit="m"))
    robot = data.get("robot", "")
    if not isinstance(robot, str):
        raise VoxwalkError(f"{source}: robot: expected a robot name (string), got {robot!r}")
    start = data.get("start", {"x_m": 0.0, "y_m": 0.0})
    # absent or 0: the robot's standard waist height (voxwalk.walking.wholebody)
    z0 = read_number(data, "initial_waist_height_m", f"{source}:", 0.0, MAX_WAIST_HEIGHT_M, default=0.0, unit="m")
    _check_goal_path(data, source)
    known = {"format", "version", "robot", "start", "initial_waist_height_m", "steps", "stop"}
    return Plan(robot=robot, start=_pose(start, f"{source}: start"), initial_waist_height_m=z0, steps=steps,
                stop=stop, extra={k: v for k, v in data.items() if k not in known})


def load_plan(path: str | Path) -> Plan:
    return plan_from_json(read_json(path, "plan file"), str(path))
