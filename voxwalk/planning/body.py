"""The posed robot's body against the map: a voxelised 2.5-D body image per posture class.

For every posture class (a waist height of a ladder from the standard height down to the lowest
safe one, times a width posture along the envelope's narrowing path: waist twist, then folded
arms), the robot is posed with Pinocchio (legs by IK, feet a step apart each way, so the image
covers both stances of a walk) and every collision geometry of its URDF is projected onto the
floor: the convex hull of its points, filled with the geometry's top. The result is a *body
image* in the robot's heading frame (feet centre at the origin, x forward, y left): per 2-D cell,
the height of the body's top above the floor (0 = no body). This is the multi-layered body image
idea of Okada et al. (the paper's ref. [9]) at the map's resolution, with the clearance margins
and the walker's measured sway added by a grey dilation (per side, in the heading frame).

A body pose ``(x, y, yaw)`` fits a free-height map (per map column, the height of the free run
from the floor: :class:`~voxwalk.planning.movable.MovableSpace`) when every body cell's top is
below the free height of the column it covers. :class:`BodyModel.fits` checks all posture classes
at once (one gather per pose); rotated cell offsets are tabulated per heading bin.

What this does not model: a body part *above* an obstacle (an arm over a table) counts as a
collision, because the free height is measured from the floor up (conservative).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..config import check, field, to_dict
from ..errors import VoxwalkError
from ..robot.config import RobotConfig
from ..robot.envelope import Envelope, EnvelopeConfig, Posture, PostureModel

BODY_VERSION = 3
NO_BODY_M = 1e3    # bottom of a cell without body
LEVEL_NONE = 127   # layer of a cell without body (before it is set to 0)
HEADING_SAMPLES_PER_BIN = 1  # headings within a bin that its rotated table covers (1 = the bin's own)


@dataclass(frozen=True)
class BodyConfig:
    waist_levels: int = field(7, "waist heights of the posture ladder, from the standard height down to the "
                                 "lowest safe one (evenly spaced)")
    width_levels: int = field(8, "width postures of the ladder, evenly spaced along the envelope's narrowing "
                                 "path (standard .. waist twisted .. arms folded)")
    step_length_m: float = field(0.20, "the body image covers the feet this far apart, either foot ahead [m]")
    height_margin_m: float = field(0.05, "clearance kept above the body's top [m]")
    side_margin_m: float = field(0.01, "clearance kept beside the body, each side [m] (added to the sway)")
    front_margin_m: float = field(0.02, "clearance kept ahead of and behind the body [m] (added to the sway)")
    # without sway_from_gait: one sway for every class; the defaults are Talos's measured upper-body
    # excursions beyond the planned pose for forward steps at the standard posture, + 1 cm (an earlier
    # measurement of benchmarks/gait.py; side steps reach 0.12 m a side)
    sway_from_gait: bool = field(False, "per posture class, the sway the walker was measured to have (configs/"
                                        "robots/<robot>_gait.yaml, benchmarks/gait.py: forward, backward and turn "
                                        "steps at the standard, ducked and twisted-folded postures, interpolated "
                                        "between them); false, or no gait file: sway_left/right/forward_m for "
                                        "every class. Off by default: measured on the suite's exact-geometry maps, "
                                        "3 of 12 plans then stall in the footstep placement")
    sway_left_m: float = field(0.065, "the walker's largest body excursion to the left of the planned pose [m]")
    sway_right_m: float = field(0.092, "the walker's largest body excursion to the right of the planned pose [m]")
    sway_forward_m: float = field(0.085, "the walker's largest body excursion along the heading, either way [m]")
    heading_bins: int = field(48, "heading bins of the tabulated rotated body images (360 deg / bins each); a "
                                  "pose is checked with the image of its nearest bin (the margins cover the "
                                  "half-bin rotation: 3.75 deg moves a 0.35 m corner by 2.3 cm)")
    levels_m: tuple[float, ...] = field((0.0, 0.3, 0.6, 0.9, 1.2), "free-height layers: a body cell whose lowest "
                                        "point is above a layer needs free space only from that layer up (an arm "
                                        "needs no observed floor under it) [m]")

    def __post_init__(self):
        check(self.waist_levels >= 1, "waist_levels", "an integer >= 1", self.waist_levels)
        check(self.width_levels >= 1, "width_levels", "an integer >= 1", self.width_levels)
        check(self.heading_bins >= 4, "heading_bins", "an integer >= 4", self.heading_bins)
        check(len(self.levels_m) >= 1 and self.levels_m[0] == 0.0 and all(
            math.isfinite(b) and b > a for a, b in zip(self.levels_m, self.levels_m[1:])), "levels_m",
            "ascending finite heights starting at 0", self.levels_m)
        for k in ("step_length_m", "height_margin_m", "side_margin_m", "front_margin_m", "sway_left_m",
                  "sway_right_m", "sway_forward_m"):
            v = getattr(self, k)
            check(math.isfinite(v) and 0 <= v <= 1.0, k, "a length in [0, 1] m", v)


CORE_BODY = dict(sway_from_gait=False, sway_left_m=0.0, sway_right_m=0.0, sway_forward_m=0.0, side_margin_m=0.01,
                 front_margin_m=0.01, height_margin_m=0.02)  # the body itself and a voxel's rounding: what must be observed free


@dataclass(frozen=True)
class PostureClass:
    """One rung of the posture ladder. ``u`` is the position along the envelope's narrowing path
    (0 = standard width posture)."""

    index: int
    waist_height_m: float
    u: float
    torso_yaw_rad: float
    arms: str
    height_m: float      # body top [m]
    width_m: float       # twice the largest lateral reach [m]
    depth_m: float       # extent along the heading [m]
    sway_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # (left, right, along the heading) grown into its image

    def __post_init__(self):
        object.__setattr__(self, "sway_m", tuple(float(v) for v in self.sway_m))


def _rasterise(points_by_geom: list[np.ndarray], res_m: float, half_x: int, half_y: int) -> tuple[np.ndarray, np.ndarray]:
    """(top, bottom) body images (2*half_x+1, 2*half_y+1) float32: per cell the highest top and the
    lowest bottom of the geometries whose floor projection (convex hull) covers it (top 0 and
    bottom ``NO_BODY_M`` where none does); cell (half_x, half_y) is the origin."""
    import cv2

    top = np.zeros((2 * half_x + 1, 2 * half_y + 1), np.float32)
    bottom = np.full_like(top, NO_BODY_M)
    for pts in points_by_geom:
        if len(pts) == 0:
            continue
        zt, zb = float(pts[:, 2].max()), float(max(pts[:, 2].min(), 0.0))
        if zt <= 0:
            continue
        # pixel coordinates: column = y index, row = x index (cv2 takes (col, row) points)
        ij = np.stack([pts[:, 1] / res_m + half_y, pts[:, 0] / res_m + half_x], 1)
        hull = cv2.convexHull(np.round(ij).astype(np.int32))
        mask = np.zeros(top.shape, np.uint8)
        cv2.fillConvexPoly(mask, hull, 1)
        m = mask.astype(bool)
        top[m] = np.maximum(top[m], zt)
        bottom[m] = np.minimum(bottom[m], zb)
    return top, bottom


def _max_filter(img: np.ndarray, res_m: float, left_m: float, right_m: float, fwd_m: float) -> np.ndarray:
    """Grey dilation (max filter) of an image in the heading frame: ``left_m`` towards +y,
    ``right_m`` towards -y, ``fwd_m`` both ways along x (rounded up to whole cells)."""
    out = img.copy()
    nl, nr, nf = (int(math.ceil(v / res_m - 1e-9)) for v in (left_m, right_m, fwd_m))
    acc = out.copy()
    for d in range(1, nl + 1):
        acc[:, d:] = np.maximum(acc[:, d:], out[:, :-d])
    for d in range(1, nr + 1):
        acc[:, :-d] = np.maximum(acc[:, :-d], out[:, d:])
    out = acc
    acc = out.copy()
    for d in range(1, nf + 1):
        acc[d:, :] = np.maximum(acc[d:, :], out[:-d, :])
        acc[:-d, :] = np.maximum(acc[:-d, :], out[d:, :])
    return acc


def level_of_bottom(bottom_m: np.ndarray, levels_m: tuple[float, ...]) -> np.ndarray:
    """int8 index of the highest free-height layer at or below each bottom (0 = from the floor)."""
    lv = np.asarray(levels_m, np.float64)
    return np.clip(np.searchsorted(lv, np.asarray(bottom_m, np.float64) + 1e-9, side="right") - 1, 0,
                   len(lv) - 1).astype(np.int8)


class BodyModel:
    """Body images of a robot's posture ladder at one resolution, tabulated per heading bin.

    ``classes`` (K,) the ladder; ``images`` (K, nx, ny) float32 tops (margins and sway included; 0 =
    no body) and ``levels`` (K, nx, ny) int8 the free-height layer each cell is checked from (the
    highest layer of ``cfg.levels_m`` below the cell's lowest body point), in the heading frame
    (feet centre at cell (nx // 2, ny // 2), x forward); ``res_m`` the cell size (the map's).
    A free-height map for the checks is (layers, rows, columns): per layer, the free run from
    that layer's height up (:class:`~voxwalk.planning.freespace.FreeSpace`)."""

    def __init__(self, classes: list[PostureClass], images: np.ndarray, levels: np.ndarray, res_m: float,
                 cfg: BodyConfig, robot: str = ""):
        images = np.asarray(images, np.float32)
        levels = np.asarray(levels, np.int8)
        if images.ndim != 3 or images.shape[0] != len(classes) or levels.shape != images.shape:
            raise VoxwalkError(f"BodyModel: expected ({len(classes)}, nx, ny) images and levels, got "
                               f"{images.shape} and {levels.shape}")
        self.classes, self.images, self.levels = classes, images, levels
        self.res_m, self.cfg, self.robot = float(res_m), cfg, robot
        self.half_x, self.half_y = images.shape[1] // 2, images.shape[2] // 2
        self.waist_levels_m = np.array(sorted({c.waist_height_m for c in classes}))
        self.u_levels = np.array(sorted({c.u for c in classes}))
        self._class_at = {(c.waist_height_m, c.u): c.index for c in classes}
        self._tables: dict = {}
        self.radius_cells = int(math.ceil(math.hypot(self.half_x, self.half_y))) + 1

    def reach_m(self) -> float:
        """The largest horizontal distance of any body cell of any class from the feet centre
        (plus half a cell): the radius the body sweeps turning in place."""
        _, ii, jj = np.nonzero(self.images > 0)
        if len(ii) == 0:
            return 0.0
        return float(np.hypot(ii - self.half_x, jj - self.half_y).max() * self.res_m + 0.5 * self.res_m)

    # --- posture lookup ------------------------------------------------------------------
    def class_index(self, waist_level: int, u_level: int) -> int:
        return self._class_at[(float(self.waist_levels_m[waist_level]), float(self.u_levels[u_level]))]

    def heading_bin(self, yaw_rad: float) -> int:
        n = self.cfg.heading_bins
        return int(round(yaw_rad / (2 * math.pi / n))) % n

    # --- rotated tables ------------------------------------------------------------------
    def table(self, hbin: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(di, dj, tops, levels): integer cell offsets (M,) of the body rotated to heading
        ``hbin``, the tops (K, M) per class (0 = no body there) and their layers (K, M).
        Each rotated cell takes the highest top and the lowest layer of the heading-frame cells
        whose square touches it (with ``HEADING_SAMPLES_PER_BIN`` > 1, of every heading sampled
        within +-half a bin)."""
        key = ("table", hbin)
        if key in self._tables:
            return self._tables[key]
        half = math.pi / self.cfg.heading_bins
        ii, jj = np.nonzero((self.images > 0).any(axis=0))
        xs = (ii - self.half_x) * self.res_m
        ys = (jj - self.half_y) * self.res_m
        keys, tops_in, levs_in = [], self.images[:, ii, jj], self.levels[:, ii, jj].astype(np.int16)
        levs_in = np.where(tops_in > 0, levs_in, LEVEL_NONE)
        spread = np.linspace(-half, half, HEADING_SAMPLES_PER_BIN) if HEADING_SAMPLES_PER_BIN > 1 else [0.0]
        for yaw in hbin * 2 * half + np.asarray(spread):
            c, s = math.cos(yaw), math.sin(yaw)
            for ox in (-0.49, 0.49):
                for oy in (-0.49, 0.49):
                    px, py = xs + ox * self.res_m, ys + oy * self.res_m
                    keys.append(np.stack([np.round((c * px - s * py) / self.res_m),
                                          np.round((s * px + c * py) / self.res_m)], 1).astype(np.int64))
        n_rep = len(keys)
        keys = np.concatenate(keys)
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        K = len(self.classes)
        tops = np.zeros((K, len(uniq)), np.float32)
        levs = np.full((K, len(uniq)), LEVEL_NONE, np.int16)
        np.maximum.at(tops.T, inv, np.tile(tops_in, n_rep).T)
        np.minimum.at(levs.T, inv, np.tile(levs_in, n_rep).T)
        levs = np.where(tops > 0, levs, 0).astype(np.int8)
        out = (uniq[:, 0].copy(), uniq[:, 1].copy(), tops, levs)
        self._tables[key] = out
        return out

    def csr_table(self, hbin: int, rows: int, cols: int):
        """The compiled check's tables for maps of ``rows`` x ``cols`` per layer: (offsets and tops
        of the quick accept (per cell the highest top of any class from its lowest layer), offsets
        and tops of the quick reject (the cells every class covers: the lowest top from the highest
        layer), per-class pointers (K + 1,), per-class cell offsets and tops)."""
        key = ("csr", hbin, rows, cols)
        if key not in self._tables:
            di, dj, tops, levs = self.table(hbin)
            plane = rows * cols
            flat = (di * cols + dj).astype(np.int64)
            has = tops > 0
            lev_lo = np.where(has, levs, 127).min(axis=0)
            lev_lo = np.where(has.any(axis=0), lev_lo, 0).astype(np.int64)
            acc_off, acc_top = flat + lev_lo * plane, tops.max(axis=0)
            allc = has.all(axis=0)
            rej_off = (flat + levs.max(axis=0).astype(np.int64) * plane)[allc]
            rej_top = np.where(has, tops, np.inf).min(axis=0)[allc]
            ptr = np.zeros(len(tops) + 1, np.int64)
            offs, ctops = [], []
            for k in range(len(tops)):
                m = np.nonzero(has[k])[0]
                offs.append(flat[m] + levs[k, m].astype(np.int64) * plane)
                ctops.append(tops[k, m])
                ptr[k + 1] = ptr[k] + len(m)
            self._tables[key] = (acc_off, acc_top.astype(np.float32), rej_off, rej_top.astype(np.float32), ptr,
                                 np.concatenate(offs), np.concatenate(ctops).astype(np.float32))
        return self._tables[key]

    def first_fit(self, free: np.ndarray, i: int, j: int, hbin: int, order: np.ndarray) -> int:
        """The first class of ``order`` that fits at padded column (i, j) with heading bin ``hbin``
        on a (layers, rows, cols) free-height map (-1 if none), compiled
        (:func:`voxwalk.planning.fitcheck.first_fit_both` with no second body);
        :meth:`first_fit_numpy` is its reference."""
        from .fitcheck import first_fit_both, no_tables

        _, rows, cols = free.shape
        a = self.csr_table(hbin, rows, cols)
        flat = free.reshape(-1)
        return first_fit_both(flat, flat, i * cols + j, *a, *no_tables(len(self.classes)),
                              np.asarray(order, np.int64))

    def first_fit_with(self, free: np.ndarray, other: "BodyModel", free_other: np.ndarray, i: int, j: int,
                       hbin: int, order: np.ndarray) -> int:
        """The first class of ``order`` whose body fits ``free`` *and* whose body in ``other`` (the
        same ladder with other margins) fits ``free_other`` (compiled; NumPy reference:
        :meth:`fits` of both, combined)."""
        from .fitcheck import first_fit_both

        _, rows, cols = free.shape
        a = self.csr_table(hbin, rows, cols)
        b = other.csr_table(hbin, rows, cols)
        return first_fit_both(free.reshape(-1), free_other.reshape(-1), i * cols + j, *a, *b,
                              np.asarray(order, np.int64))

    def fits_compiled(self, free: np.ndarray, i: int, j: int, hbin: int) -> np.ndarray:
        """(K,) bool: which classes fit at padded column (i, j), heading bin ``hbin`` (compiled:
        :func:`voxwalk.planning.fitcheck.fits_all`; :meth:`fits` is its reference)."""
        from .fitcheck import fits_all

        _, rows, cols = free.shape
        ptr, offs, tops = self.csr_table(hbin, rows, cols)[4:]
        out = np.zeros(len(self.classes), np.bool_)
        fits_all(free.reshape(-1), i * cols + j, ptr, offs, tops, out)
        return out

    def fits(self, free: np.ndarray, i: int, j: int, hbin: int) -> np.ndarray:
        """(K,) bool: which classes fit at padded column (i, j), heading bin ``hbin`` (NumPy)."""
        di, dj, tops, levs = self.table(hbin)
        h = free[levs, i + di[None, :], j + dj[None, :]]
        return ((h >= tops) | (tops <= 0)).all(axis=1)

    def first_fit_numpy(self, free: np.ndarray, i: int, j: int, hbin: int, order: np.ndarray) -> int:
        """NumPy reference of :meth:`first_fit`."""
        ok = self.fits(free, i, j, hbin)[np.asarray(order)]
        return int(np.asarray(order)[int(np.argmax(ok))]) if ok.any() else -1

    def cells(self, free: np.ndarray, cls: int, i: int, j: int, hbin: int):
        """(di, dj, free height, top, layer) of class ``cls``'s cells at padded column (i, j)."""
        di, dj, tops, levs = self.table(hbin)
        m = tops[cls] > 0
        h = free[levs[cls, m], i + di[m], j + dj[m]]
        return di[m], dj[m], h, tops[cls, m], levs[cls, m]

    def summary(self) -> dict:
        return {"classes": len(self.classes), "res_m": self.res_m, "image_cells": list(self.images.shape[1:]),
                "config": to_dict(self.cfg)}


def _ladder(env: Envelope, cfg: BodyConfig) -> list[tuple[float, float]]:
    hs = np.linspace(env.standard_waist_height_m, env.lowest_waist_height_m, cfg.waist_levels) \
        if cfg.waist_levels > 1 else np.array([env.standard_waist_height_m])
    n = len(env.width_postures)
    # whole indices of the narrowing path (tabulated postures, no interpolation between arm postures)
    us = np.unique(np.round(np.linspace(0.0, n - 1.0, min(cfg.width_levels, n)))) if n > 1 else np.array([0.0])
    return [(round(float(h), 6), round(float(u), 6)) for h in hs for u in us]


def _geometry_points(pm: PostureModel, q: np.ndarray) -> list[np.ndarray]:
    """Per collision geometry of the posed robot, the (N, 3) world positions of its points."""
    pm.pin.forwardKinematics(pm.model, pm.data, q)
    pm.pin.updateGeometryPlacements(pm.model, pm.data, pm.geom_model, pm.geom_data)
    return [loc @ np.asarray(pm.geom_data.oMg[g].rotation).T + np.asarray(pm.geom_data.oMg[g].translation)
            for g, loc in enumerate(pm._pts)]


IMAGE_REACH_M = 1.2  # half extent of a body image [m]: Talos's arms reach < 0.6 m from the feet centre


def class_sway(robot_name: str, cfg: BodyConfig, waist_height_m: float, narrowing: float) -> tuple[float, float, float]:
    """(left, right, along the heading) sway [m] grown into a posture class's image: measured per
    posture (:func:`~voxwalk.robot.gait.class_sway_m`, ``narrowing`` 0 = standard width .. 1 =
    narrowest) with ``cfg.sway_from_gait`` and a gait file for the robot, else the config's."""
    from ..robot.gait import class_sway_m, gait_path, load_gait

    if cfg.sway_from_gait and gait_path(robot_name).is_file():
        return class_sway_m(load_gait(robot_name), waist_height_m, narrowing)
    return (cfg.sway_left_m, cfg.sway_right_m, cfg.sway_forward_m)


def posture_image(pm: PostureModel, postures: list[Posture], res_m: float, cfg: BodyConfig, half: int,
                  sway_m: tuple[float, float, float]):
    """(top image with margins, layer levels, raw top, raw bottom) of the union of ``postures``,
    grown by ``sway_m`` (left, right, along the heading) and the config's margins."""
    top, bottom = None, None
    for p in postures:
        for sl in (cfg.step_length_m, -cfg.step_length_m):
            q, _ = pm.pose(dataclasses.replace(p, step_length_m=sl))
            t, b_ = _rasterise(_geometry_points(pm, q), res_m, half, half)
            top = t if top is None else np.maximum(top, t)
            bottom = b_ if bottom is None else np.minimum(bottom, b_)
    grow = (sway_m[0] + cfg.side_margin_m, sway_m[1] + cfg.side_margin_m, sway_m[2] + cfg.front_margin_m)
    img = _max_filter(top, res_m, *grow)
    low = -_max_filter(-bottom, res_m, *grow)
    img = np.where(img > 0, img + cfg.height_margin_m, 0.0).astype(np.float32)
    return img, np.where(img > 0, level_of_bottom(low - cfg.height_margin_m, cfg.levels_m), 0), top, bottom


def compute_body_model(robot: RobotConfig, env: Envelope, res_m: float, cfg: BodyConfig = BodyConfig(),
                       env_cfg: EnvelopeConfig = EnvelopeConfig()) -> BodyModel:
    """Pose every class of the ladder and voxelise its collision geometry (a few seconds)."""
    pm = PostureModel(robot, env_cfg)
    half = int(math.ceil(IMAGE_REACH_M / res_m))
    classes, images, levels = [], [], []
    u_max = max(len(env.width_postures) - 1, 1)
    for k, (h, u) in enumerate(_ladder(env, cfg)):
        wp = env.posture_at(u)
        sway = class_sway(robot.name, cfg, h, u / u_max)
        img, lev, top, _ = posture_image(pm, [Posture(h, wp.torso_yaw_rad, None, wp.arms)], res_m, cfg, half, sway)
        body = top > 0
        xs = (np.nonzero(body.any(axis=1))[0] - half) * res_m
        ys = (np.nonzero(body.any(axis=0))[0] - half) * res_m
        classes.append(PostureClass(k, h, u, round(float(wp.torso_yaw_rad), 6), wp.arms,
                                    round(float(top.max()), 4),
                                    round(float(2 * max(-ys.min(), ys.max()) + res_m), 4),
                                    round(float(xs.max() - xs.min() + res_m), 4), sway))
        images.append(img)
        levels.append(lev)
    return BodyModel(classes, np.stack(images), np.stack(levels), res_m, cfg, robot.name)


def _cache_path(robot: RobotConfig, env: Envelope, res_m: float, cfg: BodyConfig, env_cfg: EnvelopeConfig) -> Path:
    from ..robot.gait import gait_path

    gait = gait_path(robot.name)
    measured = gait.read_text() if cfg.sway_from_gait and gait.is_file() else None
    blob = json.dumps([BODY_VERSION, to_dict(robot), env.summary(), res_m, to_dict(cfg), to_dict(env_cfg), measured],
                      sort_keys=True, default=str)
    key = hashlib.sha1(blob.encode()).hexdigest()[:16]
    d = Path(os.environ.get("VOXWALK_CACHE", Path(tempfile.gettempdir()) / "voxwalk-cache")) / "body"
    d.mkdir(parents=True, exist_ok=True)
    return d / f"{robot.name}-{key}.npz"


_BODY_MEMO: dict[Path, BodyModel] = {}


def body_model(robot: RobotConfig, env: Envelope, res_m: float, cfg: BodyConfig = BodyConfig(),
               env_cfg: EnvelopeConfig = EnvelopeConfig()) -> BodyModel:
    """:func:`compute_body_model`, cached on disk (``$VOXWALK_CACHE/body``) and in memory."""
    from ..formats.atomic import atomic_write_bytes

    path = _cache_path(robot, env, res_m, cfg, env_cfg)
    if path in _BODY_MEMO:
        return _BODY_MEMO[path]
    bm = None
    if path.is_file():
        try:
            with np.load(path, allow_pickle=False) as z:
                classes = [PostureClass(**c) for c in json.loads(str(z["classes"]))]
                bm = BodyModel(classes, z["images"], z["levels"], float(z["res_m"]), cfg, robot.name)
        except (OSError, ValueError, KeyError, TypeError):  # a stale or broken cache file: recompute
            bm = None
    if bm is None:
        bm = compute_body_model(robot, env, res_m, cfg, env_cfg)
        import io

        buf = io.BytesIO()
        np.savez_compressed(buf, images=bm.images, levels=bm.levels, res_m=np.float64(res_m),
                            classes=np.array(json.dumps([asdict(c) for c in bm.classes])))
        atomic_write_bytes(path, buf.getvalue())
    _BODY_MEMO[path] = bm
    return bm
