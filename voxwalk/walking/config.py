"""WalkConfig: every number of the walking stage, with units (defaults < --config YAML < flags)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..config import check, field
from ..errors import ConfigError


@dataclass(frozen=True)
class WalkConfig:
    # pattern generator
    dt_s: float = field(0.005, "control period of the pattern generator [s]")
    preview_s: float = field(1.6, "ZMP preview horizon [s]")
    q_e: float = field(1.0, "weight of the ZMP error in the preview cost")
    r: float = field(1e-6, "weight of the CoM jerk in the preview cost")
    vertical_correction: bool = field(True, "account for the CoM vertical acceleration in the ZMP")
    initial_hold_s: float = field(1.0, "standing still before the first weight shift [s]")
    initial_ds_s: float = field(1.0, "first weight shift onto the support foot [s]")
    final_ds_s: float = field(1.0, "last weight shift back to the feet centre [s]")
    final_hold_s: float = field(1.5, "standing still at the end [s]")
    swing_clearance_m: float = field(0.05, "swing-foot lift [m]")
    zmp_offset_x_m: float = field(0.0, "ZMP reference ahead of the sole frame [m]")
    zmp_inward_m: float = field(0.0, "ZMP reference moved from the sole centre toward the other foot [m]")
    compensation: bool = field(True, "centre-of-mass compensation of the upper body (c_err)")
    gaze_on_path: bool = field(False, "the neck yaw cancels the waist twist, so the head keeps looking along the "
                                      "path (voxwalk run --closed-loop sets it: its cameras are on the head)")
    com_ik_iterations: int = field(0, "waist corrections putting the whole-body CoM (swing leg included) on the pattern")
    # kinematic limits checked before walking
    min_waist_height_m: float | None = field(None, "lowest safe waist height [m]; null = the robot envelope's "
                                                   "(lowest_waist_height_m, the planner's lowest waist)")
    max_waist_height_m: float = field(1.04, "highest reachable waist height [m]")
    kinematic_check: bool = field(True, "run the pattern + leg IK over the plan first; refuse unreachable steps")
    max_step_length_m: float = field(0.40, "largest distance from the landing foot to the support foot [m]; "
                                           "where the robot envelope's reach at the step's waist height is "
                                           "shorter, that applies")
    envelope_robot: str = field("", "robot (name or YAML) whose envelope gives the limits above; "
                                    "load_walk_config sets it, empty = max_step_length_m only")
    # simulator
    sim_dt_s: float = field(0.0025, "physics step [s]")
    solver_iterations: int = field(100, "PyBullet constraint solver iterations")
    position_gain: float = field(1.0, "PyBullet normalised position gain of the joints")
    velocity_gain: float = field(1.0, "PyBullet normalised velocity gain of the joints")
    force_scale: float = field(1.0, "motor force limit = URDF effort limit x this")
    foot_friction: float = field(1.0, "sole friction coefficient")
    spinning_friction: float = field(0.05, "torsional friction of the soles (PyBullet spinningFriction)")
    contact_stiffness: float = field(300000.0, "sole contact stiffness per contact point [N/m] (0 = rigid)")
    contact_damping: float = field(5000.0, "sole contact damping [N s/m]")
    sim_urdf: str = field("", "URDF for the simulator (same joints); empty = the robot config's")
    settle_s: float = field(0.3, "simulated standing before the pattern starts [s]")
    # stabiliser (CoM / attitude feedback on top of the pattern)
    stabilizer: bool = field(True, "ZMP/CoM/attitude feedback stabiliser")
    k_com: float = field(0.5, "waist shift per metre of CoM error (CoM feedback)")
    k_attitude: float = field(0.0, "waist counter-rotation per radian of body tilt")
    k_foot: float = field(0.5, "foot damping control: sole rotation rate per metre of CoP error [rad/s/m]")
    foot_leak_s: float = field(0.2, "time constant pulling the sole rotation back to flat [s]")
    # failure detection
    fall_height_ratio: float = field(0.6, "fallen below this share of the planned waist height")
    fall_tilt_rad: float = field(0.7, "fallen beyond this body roll/pitch [rad]")
    zmp_min_force_n: float = field(30.0, "a foot carries weight above this normal force [N]")
    # outputs
    video: bool = field(True, "write video.mp4")
    video_fps: int = field(10, "video frames per second of simulated time")
    video_size_px: tuple[int, int] = field((320, 240), "video frame width, height [px]")
    snapshot_every_s: float = field(2.5, "snapshot strip period [s]")
    video_process: bool = field(True, "render the video and snapshots in a second process, in parallel with the "
                                      "simulation (the same images; off: on the simulation's thread)")
    clearance_every_s: float = field(0.05, "scene clearance check period [s]")

    def humanoid_params(self):
        """The simulated humanoid's joint control and contact parameters
        (:class:`voxwalk.sim.humanoid.HumanoidSimParams`) from this config."""
        from ..sim.humanoid import HumanoidSimParams

        return HumanoidSimParams(self.position_gain, self.velocity_gain, self.force_scale, self.foot_friction,
                                 self.sim_urdf, self.spinning_friction, self.contact_stiffness, self.contact_damping)

    def __post_init__(self):
        check(self.dt_s > 0, "dt_s", "a positive period in seconds", self.dt_s)
        check(self.sim_dt_s > 0 and abs(self.dt_s / self.sim_dt_s - round(self.dt_s / self.sim_dt_s)) < 1e-6,
              "sim_dt_s", "a positive physics step dividing dt_s", self.sim_dt_s)
        check(self.preview_s >= 2 * self.dt_s, "preview_s", "a horizon of at least two control periods",
              self.preview_s)
        check(self.solver_iterations >= 1, "solver_iterations", "a positive integer", self.solver_iterations)
        check(self.min_waist_height_m is None or 0 < self.min_waist_height_m < self.max_waist_height_m,
              "min_waist_height_m", "null or 0 < min_waist_height_m < max_waist_height_m", self.min_waist_height_m)
        check(self.max_step_length_m > 0, "max_step_length_m", "a positive length [m]", self.max_step_length_m)
        check(self.video_fps >= 1, "video_fps", "a positive integer", self.video_fps)
        check(self.swing_clearance_m >= 0, "swing_clearance_m", "a non-negative height [m]", self.swing_clearance_m)


@dataclass(frozen=True)
class StepLimits:
    """The walker's kinematic limits for one walk config (:func:`step_limits`): the waist range,
    and the longest landing-to-support foot distance over the envelope's waist heights."""

    min_waist_height_m: float
    max_waist_height_m: float
    waist_heights_m: tuple[float, ...]     # ascending; empty = max_distance_m[0] everywhere
    max_distance_m: tuple[float, ...]      # at each waist height [m]
    source: str                            # where the limits come from (for messages)

    def max_step_length_m(self, waist_height_m: float) -> float:
        """Largest distance from the landing foot to the support foot at this waist height [m]."""
        if len(self.waist_heights_m) < 2:
            return self.max_distance_m[0]
        return float(np.interp(waist_height_m, self.waist_heights_m, self.max_distance_m))


@functools.lru_cache(maxsize=16)
def step_limits(cfg: WalkConfig) -> StepLimits:
    """The limits of ``cfg``: the waist range and ``max_step_length_m``, tightened by the
    envelope of ``cfg.envelope_robot`` (the one the planner reads): its lowest safe waist height
    when ``min_waist_height_m`` is null, and at each waist height its longest step (feet apart
    along x in the standard stance, :meth:`Envelope.step_length_limit_m`) as a distance between
    the feet, ``hypot(step, feet_spread_m)``."""
    if not cfg.envelope_robot:
        if cfg.min_waist_height_m is None:
            raise ConfigError("walk config: min_waist_height_m: expected a height [m] when envelope_robot is empty "
                              "(null takes it from the robot envelope; load_walk_config(robot) sets envelope_robot)")
        return StepLimits(cfg.min_waist_height_m, cfg.max_waist_height_m, (), (cfg.max_step_length_m,), "config")
    from ..robot.envelope import robot_envelope

    env = robot_envelope(cfg.envelope_robot)
    reach = np.hypot(env.max_step_length_m, env.feet_spread_m)
    lowest = env.lowest_waist_height_m if cfg.min_waist_height_m is None else cfg.min_waist_height_m
    return StepLimits(float(lowest), cfg.max_waist_height_m, tuple(float(h) for h in env.waist_heights_m),
                      tuple(float(d) for d in np.minimum(reach, cfg.max_step_length_m)),
                      f"the {env.robot} envelope")


def walk_config_path(robot_name: str) -> "Path | None":
    """``configs/walk/<robot>.yaml`` (the robot's simulator settings), if there is one."""
    from pathlib import Path

    from ..robot.config import CONFIG_DIR

    p = Path(CONFIG_DIR) / "walk" / f"{robot_name}.yaml"
    return p if p.is_file() else None


def load_walk_config(robot_name: str = "talos", config_file=None, overrides: dict | None = None,
                     spec_overrides: dict | None = None, envelope_robot: str | None = None) -> WalkConfig:
    """defaults < configs/walk/<robot>.yaml < a walk spec's ``walk:`` section < ``config_file``
    < ``overrides`` (flags; None = not given). The limits left null come from ``robot_name``'s
    envelope (:func:`step_limits`): ``envelope_robot`` (a robot name or YAML), default ``robot_name``."""
    from ..config import resolve

    cfg = WalkConfig(envelope_robot=envelope_robot or robot_name)
    robot_file = walk_config_path(robot_name)
    if robot_file is not None:
        cfg = resolve(WalkConfig, robot_file, base=cfg)
    if spec_overrides:
        cfg = resolve(WalkConfig, None, overrides=spec_overrides, base=cfg)
    if config_file is not None:
        cfg = resolve(WalkConfig, config_file, base=cfg)
    if overrides:
        cfg = resolve(WalkConfig, None, overrides=overrides, base=cfg)
    return cfg
