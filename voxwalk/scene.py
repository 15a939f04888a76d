"""Scene descriptions: ``configs/scenes/<name>.yaml`` -> a frozen :class:`SceneConfig`.

A scene is a textured floor plus ``gates`` (boards with a rectangular opening, across the
walking axis), ``boxes`` (centre, size, yaw), ``chessboards`` (for calibration) and static
``robots`` (posed copies of a robot model), and optionally a ``navigation`` task (a goal, what
must happen, and which behaviour the scene tests). The same description builds the PyBullet world
(``voxwalk.sim.world``) and gives the exact geometry later stages evaluate against
(:func:`scene_boxes`). World frame: x forward along the walking axis, y left, z up, the floor at
z = 0, the walking robot starting at ``start_xy_m`` facing ``start_yaw_rad``.

Bundled scenes are loaded by name relative to ``configs/scenes/`` without the suffix:
``load_scene("gates")``, and the navigation suite in ``configs/scenes/nav/`` as
``load_scene("nav/l_corridor")`` (:func:`nav_scene_names` lists them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from .config import check, field, from_dict, load_yaml
from .errors import ConfigError
from .geometry import rot_z

SCENE_DIR = Path(__file__).resolve().parents[1] / "configs" / "scenes"


@dataclass(frozen=True)
class Opening:
    width_m: float = field(1.0, "opening width along y [m]")
    height_m: float = field(1.2, "opening height [m]")
    bottom_m: float = field(0.0, "height of the opening's lower edge above the floor [m]")
    lateral_m: float = field(0.0, "offset of the opening's centre from the board's centre along y [m]")

    def __post_init__(self):
        check(self.width_m > 0, "width_m", "a positive width in metres", self.width_m)
        check(self.height_m > 0, "height_m", "a positive height in metres", self.height_m)
        check(self.bottom_m >= 0, "bottom_m", "a non-negative height in metres", self.bottom_m)


@dataclass(frozen=True)
class Gate:
    name: str = field("gate", "label")
    distance_m: float = field(4.0, "x of the board's mid-plane [m]")
    lateral_m: float = field(0.0, "y of the board's centre [m]")
    width_m: float = field(2.0, "board width along y [m]")
    height_m: float = field(2.0, "board height [m] (from the floor)")
    thickness_m: float = field(0.05, "board thickness along x [m]")
    opening: Opening | None = field(Opening(), "the hole in the board (null = solid board)")
    note: str = field("", "free text: why these numbers")

    def __post_init__(self):
        check(self.width_m > 0, "width_m", "a positive width in metres", self.width_m)
        check(self.height_m > 0, "height_m", "a positive height in metres", self.height_m)
        check(self.thickness_m > 0, "thickness_m", "a positive thickness in metres", self.thickness_m)
        o = self.opening
        if o is not None:
            check(abs(o.lateral_m) + o.width_m / 2 <= self.width_m / 2 + 1e-9, "opening.width_m",
                  f"an opening that fits inside the {self.width_m} m wide board", o.width_m)
            check(o.bottom_m + o.height_m <= self.height_m + 1e-9, "opening.height_m",
                  f"bottom_m + height_m <= the board height {self.height_m} m", o.bottom_m + o.height_m)


@dataclass(frozen=True)
class Box:
    name: str = field("box", "label")
    center_m: tuple[float, float, float] = field((2.0, 0.0, 0.25), "box centre [m]")
    size_m: tuple[float, float, float] = field((0.5, 0.5, 0.5), "full extents along its own x, y, z [m]")
    yaw_rad: float = field(0.0, "rotation about z [rad]")

    def __post_init__(self):
        check(all(s > 0 for s in self.size_m), "size_m", "three positive extents in metres", self.size_m)


@dataclass(frozen=True)
class Chessboard:
    name: str = field("chessboard", "label")
    center_m: tuple[float, float, float] = field((2.0, 0.0, 1.4), "board centre [m]")
    rpy_rad: tuple[float, float, float] = field((0.0, 0.0, 0.0), "orientation [rad]; identity = facing -x")
    inner_corners: tuple[int, int] = field((9, 6), "inner corners (columns, rows), OpenCV's pattern size")
    square_m: float = field(0.06, "square side [m]")
    thickness_m: float = field(0.01, "board thickness [m]")

    def __post_init__(self):
        check(self.square_m > 0, "square_m", "a positive square size in metres", self.square_m)
        check(min(self.inner_corners) >= 2, "inner_corners", "at least 2 x 2 inner corners", self.inner_corners)


@dataclass(frozen=True)
class StaticRobot:
    robot: str = field("talos", "robot config name or path")
    xy_m: tuple[float, float] = field((0.0, 0.0), "position of the feet centre [m]")
    yaw_rad: float = field(0.0, "heading [rad]")
    posture: Literal["standard", "folded_arms"] = field("standard", "posture from the robot config")


@dataclass(frozen=True)
class Floor:
    enabled: bool = field(True, "draw a floor")
    center_m: tuple[float, float] = field((6.0, 0.0), "floor centre [m]")
    size_m: tuple[float, float] = field((30.0, 14.0), "floor extents along x, y [m]")
    texel_m: float = field(0.02, "texture cell size on the floor [m]")

    def __post_init__(self):
        check(all(s > 0 for s in self.size_m), "size_m", "positive floor extents in metres", self.size_m)
        check(self.texel_m > 0, "texel_m", "a positive texel size in metres", self.texel_m)


@dataclass(frozen=True)
class Texture:
    seed: int = field(0, "random seed of all surface textures")
    texel_m: float = field(0.01, "texture cell size on objects [m] (about 2-3 px at 4 m)")
    contrast: float = field(1.0, "0..1, 1 = full black-to-white random texture")
    blur_texels: float = field(0.6, "Gaussian smoothing of the texture [texels]")

    def __post_init__(self):
        check(self.texel_m > 0, "texel_m", "a positive texel size in metres", self.texel_m)
        check(0 < self.contrast <= 1, "contrast", "a contrast in (0, 1]", self.contrast)
        check(self.blur_texels >= 0, "blur_texels", "a non-negative blur", self.blur_texels)


@dataclass(frozen=True)
class Trajectory:
    """Default camera path of ``voxwalk capture`` for this scene."""

    kind: Literal["straight", "circle", "random"] = field("straight", "path kind")
    start_xy_m: tuple[float, float] = field((0.0, 0.0), "straight: first rig position [m]")
    end_xy_m: tuple[float, float] = field((3.0, 0.0), "straight: last rig position [m]")
    center_m: tuple[float, float, float] = field((0.0, 0.0, 0.8), "circle/random: point looked at [m]")
    radius_m: float = field(3.0, "circle: radius [m]; random: mean distance [m]")
    step_deg: float = field(15.0, "circle: angle between views [deg]")
    frames: int = field(4, "number of frames (straight/random; circle uses 360/step_deg)")
    pitch_down_deg: float | None = field(None, "straight: camera pitch down [deg]; null = eq. (8)-(10)")

    def __post_init__(self):
        check(self.frames >= 1, "frames", "at least 1 frame", self.frames)
        check(self.radius_m > 0, "radius_m", "a positive radius in metres", self.radius_m)
        check(0 < self.step_deg <= 360, "step_deg", "an angle in (0, 360] degrees", self.step_deg)


NavExpect = Literal["goal_reached", "no_path", "unreachable_goal", "blocked"]


@dataclass(frozen=True)
class Navigation:
    """A goal for ``voxwalk run --goal`` and the outcome the scene is built for.

    ``expect``: ``goal_reached`` (feet centre within 0.10 m of the goal, heading within 0.2 rad
    when ``goal_yaw_rad`` is given), ``no_path`` (the goal is on free floor but no collision-free
    way leads there for any posture), ``unreachable_goal`` (the goal itself is inside an obstacle:
    refused with a reason), ``blocked`` (the robot must stop before an impassable opening)."""

    goal_xy_m: tuple[float, float] = field((0.0, 0.0), "goal position of the feet centre [m]")
    goal_yaw_rad: float | None = field(None, "goal heading [rad] (null = any heading)")
    expect: NavExpect = field("goal_reached", "what must happen: goal_reached, no_path, unreachable_goal, blocked")
    tests: str = field("", "one sentence: which behaviour the scene tests")

    def __post_init__(self):
        check(all(math.isfinite(v) for v in self.goal_xy_m), "goal_xy_m", "two finite numbers in metres",
              self.goal_xy_m)
        check(self.goal_yaw_rad is None or math.isfinite(self.goal_yaw_rad), "goal_yaw_rad",
              "a finite angle in radians or null", self.goal_yaw_rad)
        check(bool(self.tests.strip()), "tests", "one sentence saying which behaviour the scene tests",
              self.tests)


@dataclass(frozen=True)
class SceneConfig:
    name: str = field("scene", "scene name")
    description: str = field("", "what the scene is for")
    start_xy_m: tuple[float, float] = field((0.0, 0.0), "walking robot's start position [m]")
    start_yaw_rad: float = field(0.0, "walking robot's start heading [rad]")
    floor: Floor = field(Floor(), "floor plane")
    texture: Texture = field(Texture(), "surface textures")
    gates: tuple[Gate, ...] = field((), "boards with openings")
    boxes: tuple[Box, ...] = field((), "boxes")
    chessboards: tuple[Chessboard, ...] = field((), "calibration targets")
    robots: tuple[StaticRobot, ...] = field((), "static posed robots")
    trajectory: Trajectory = field(Trajectory(), "default capture path")
    navigation: Navigation | None = field(None, "goal and expected outcome for `voxwalk run --goal` (null = none)")
    source: str = field("", "file this scene came from (filled in by the loader)")


def scene_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ConfigError(f"{p}: no such scene file")
        return p
    cand = SCENE_DIR / f"{name_or_path}.yaml"
    if not cand.is_file():
        known = sorted(q.relative_to(SCENE_DIR).with_suffix("").as_posix() for q in SCENE_DIR.rglob("*.yaml"))
        raise ConfigError(f"unknown scene {str(name_or_path)!r}; available: {', '.join(known)} (or a YAML path)")
    return cand


def nav_scene_names() -> list[str]:
    """The bundled navigation suite: ``["nav/bar_corridor", ...]`` (``configs/scenes/nav/``), sorted."""
    return sorted(f"nav/{q.stem}" for q in (SCENE_DIR / "nav").glob("*.yaml"))


def load_scene(name_or_path: str | Path) -> SceneConfig:
    """Load and validate a scene by bundled name (``gates``, ``nav/l_corridor``) or YAML path."""
    path = scene_path(name_or_path)
    data = load_yaml(path)
    data.setdefault("source", str(path))
    if isinstance(data.get("navigation"), dict):  # its own errors, not "expected a mapping or null"
        data["navigation"] = from_dict(Navigation, data["navigation"], source=str(path), prefix="navigation.")
    return from_dict(SceneConfig, data, source=str(path))


# --- exact geometry ------------------------------------------------------------------------

@dataclass(frozen=True)
class OrientedBox:
    """A box of full extents ``size_m`` centred at ``center_m``, rotated by ``yaw_rad`` about z
    (``rpy_rad`` for chessboards). ``kind``: gate, box, chessboard."""

    name: str
    kind: str
    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...]  # 3x3, world_from_box

    @property
    def R(self) -> np.ndarray:
        return np.asarray(self.rotation, dtype=np.float64)

    def contains(self, points_m: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Boolean mask of (N, 3) world points inside the box (grown by ``margin_m``)."""
        local = (np.asarray(points_m, dtype=np.float64) - np.asarray(self.center_m)) @ self.R
        half = np.asarray(self.size_m) / 2.0 + margin_m
        return np.all(np.abs(local) <= half, axis=1)

    def corners(self) -> np.ndarray:
        s = np.asarray(self.size_m) / 2.0
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=np.float64)
        return (signs * s) @ self.R.T + np.asarray(self.center_m)


def _box(name: str, kind: str, center, size, R) -> OrientedBox:
    return OrientedBox(name, kind, tuple(float(c) for c in center), tuple(float(s) for s in size),
                       tuple(tuple(float(v) for v in row) for row in np.asarray(R)))


def gate_boxes(g: Gate) -> list[OrientedBox]:
    """A board with an opening as up to four boxes (left, right, below, above the opening)."""
    x, t = g.distance_m, g.thickness_m
    y0, y1 = g.lateral_m - g.width_m / 2, g.lateral_m + g.width_m / 2
    I = np.eye(3)
    if g.opening is None:
        return [_box(g.name, "gate", (x, g.lateral_m, g.height_m / 2), (t, g.width_m, g.height_m), I)]
    o = g.opening
    oy0 = g.lateral_m + o.lateral_m - o.width_m / 2
    oy1 = g.lateral_m + o.lateral_m + o.width_m / 2
    oz0, oz1 = o.bottom_m, o.bottom_m + o.height_m
    parts = []
    # (name, y range, z range); the side parts run the full board height.
    for part, (ya, yb), (za, zb) in (
        ("right", (y0, oy0), (0.0, g.height_m)),
        ("left", (oy1, y1), (0.0, g.height_m)),
        ("below", (oy0, oy1), (0.0, oz0)),
        ("above", (oy0, oy1), (oz1, g.height_m)),
    ):
        if yb - ya > 1e-6 and zb - za > 1e-6:
            parts.append(_box(f"{g.name}/{part}", "gate", (x, (ya + yb) / 2, (za + zb) / 2),
                              (t, yb - ya, zb - za), I))
    return parts


def chessboard_box(c: Chessboard) -> OrientedBox:
    from .geometry import rpy_matrix

    cols, rows = c.inner_corners
    w, h = (cols + 1) * c.square_m, (rows + 1) * c.square_m
    margin = c.square_m  # one white square of border on each side
    return _box(c.name, "chessboard", c.center_m, (c.thickness_m, w + 2 * margin, h + 2 * margin),
                rpy_matrix(*c.rpy_rad))


def scene_boxes(scene: SceneConfig) -> list[OrientedBox]:
    """Every box-shaped solid of the scene in world coordinates (not the floor, not robots)."""
    out: list[OrientedBox] = []
    for g in scene.gates:
        out.extend(gate_boxes(g))
    for b in scene.boxes:
        out.append(_box(b.name, "box", b.center_m, b.size_m, rot_z(b.yaw_rad)))
    for c in scene.chessboards:
        out.append(chessboard_box(c))
    return out


def gate_summary(scene: SceneConfig) -> list[dict]:
    """Per gate: position and free opening (for plots and reports)."""
    rows = []
    for g in scene.gates:
        o = g.opening
        rows.append({
            "name": g.name, "distance_m": g.distance_m, "thickness_m": g.thickness_m,
            "opening_width_m": o.width_m if o else 0.0, "opening_height_m": o.height_m if o else 0.0,
            "opening_bottom_m": o.bottom_m if o else 0.0,
            "opening_center_y_m": (g.lateral_m + o.lateral_m) if o else g.lateral_m,
        })
    return rows


def circle_views(center_m, radius_m: float, step_deg: float) -> list[tuple[np.ndarray, float]]:
    """(position on the circle at the centre's height, heading towards the centre) every step."""
    n = max(1, int(round(360.0 / step_deg)))
    cx, cy, cz = center_m
    views = []
    for i in range(n):
        a = math.radians(i * step_deg)
        pos = np.array([cx + radius_m * math.cos(a), cy + radius_m * math.sin(a), cz])
        views.append((pos, a + math.pi))
    return views
