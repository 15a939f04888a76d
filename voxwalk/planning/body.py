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

BODY_VERSION = 1
LAZY_CLASSES = 6  # classes checked one by one (cheapest first) before checking the rest at once
HEADING_SAMPLES_PER_BIN = 3  # headings within a bin that its rotated table covers (ends and middle)


@dataclass(frozen=True)
class BodyConfig:
    waist_levels: int = field(7, "waist heights of the posture ladder, from the standard height down to the "
                                 "lowest safe one (evenly spaced)")
    width_levels: int = field(8, "width postures of the ladder, evenly spaced along the envelope's narrowing "
                                 "path (standard .. waist twisted .. arms folded)")
    step_length_m: float = field(0.20, "the body image covers the feet this far apart, either foot ahead [m]")
    height_margin_m: float = field(0.05, "clearance kept above the body's top [m]")
    side_margin_m: float = field(0.03, "clearance kept beside the body, each side [m] (added to the sway)")
    front_margin_m: float = field(0.03, "clearance kept ahead of and behind the body [m] (added to the sway)")
    sway_left_m: float = field(0.075, "the walker's largest body excursion to the left of the planned pose [m] "
                                      "(measured: pelvis -5..+7.5 cm on the gates walk)")
    sway_right_m: float = field(0.05, "the walker's largest body excursion to the right of the planned pose [m]")
    sway_forward_m: float = field(0.03, "the walker's largest body excursion along the heading, either way [m]")
    heading_bins: int = field(24, "heading bins of the tabulated rotated body images (360 deg / bins each)")

    def __post_init__(self):
        check(self.waist_levels >= 1, "waist_levels", "an integer >= 1", self.waist_levels)
        check(self.width_levels >= 1, "width_levels", "an integer >= 1", self.width_levels)
        check(self.heading_bins >= 4, "heading_bins", "an integer >= 4", self.heading_bins)
        for k in ("step_length_m", "height_margin_m", "side_margin_m", "front_margin_m", "sway_left_m",
                  "sway_right_m", "sway_forward_m"):
            v = getattr(self, k)
            check(math.isfinite(v) and 0 <= v <= 1.0, k, "a length in [0, 1] m", v)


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


def _rasterise(points_by_geom: list[np.ndarray], res_m: float, half_x: int, half_y: int) -> np.ndarray:
    """Body image (2*half_x+1, 2*half_y+1) float32: per cell the highest top of the geometries whose
    floor projection (convex hull) covers it; cell (half_x, half_y) is the origin."""
    import cv2

    img = np.zeros((2 * half_x + 1, 2 * half_y + 1), np.float32)
    for pts in points_by_geom:
        if len(pts) == 0:
            continue
        top = float(pts[:, 2].max())
        if top <= 0:
            continue
        # pixel coordinates: column = y index, row = x index (cv2 takes (col, row) points)
        ij = np.stack([pts[:, 1] / res_m + half_y, pts[:, 0] / res_m + half_x], 1)
        hull = cv2.convexHull(np.round(ij).astype(np.int32))
        tmp = np.zeros_like(img)
        cv2.fillConvexPoly(tmp, hull, top)
        np.maximum(img, tmp, out=img)
    return img


def _dilate(img: np.ndarray, res_m: float, left_m: float, right_m: float, fwd_m: float) -> np.ndarray:
    """Grey dilation (max filter) of a body image: ``left_m`` towards +y, ``right_m`` towards -y,
    ``fwd_m`` both ways along x (rounded up to whole cells)."""
    out = img.copy()
    nl, nr, nf = (int(math.ceil(v / res_m - 1e-9)) for v in (left_m, right_m, fwd_m))
    # along y: a body cell at j covers j - nr .. j + nl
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


class BodyModel:
    """Body images of a robot's posture ladder at one resolution, tabulated per heading bin.

    ``classes`` (K,) the ladder, cheapest (standard) first in waist height then width order;
    ``images`` (K, nx, ny) float32 tops with margins and sway, in the heading frame;
    ``res_m`` the cell size (the map's resolution)."""

    def __init__(self, classes: list[PostureClass], images: np.ndarray, res_m: float, cfg: BodyConfig,
                 robot: str = ""):
        images = np.asarray(images, np.float32)
        if images.ndim != 3 or images.shape[0] != len(classes):
            raise VoxwalkError(f"BodyModel: expected ({len(classes)}, nx, ny) images, got {images.shape}")
        self.classes, self.images, self.res_m, self.cfg, self.robot = classes, images, float(res_m), cfg, robot
        self.half_x, self.half_y = images.shape[1] // 2, images.shape[2] // 2
        self.waist_levels_m = np.array(sorted({c.waist_height_m for c in classes}))
        self.u_levels = np.array(sorted({c.u for c in classes}))
        self._class_at = {(c.waist_height_m, c.u): c.index for c in classes}
        self._tables: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.radius_cells = int(math.ceil(math.hypot(self.half_x, self.half_y))) + 1

    # --- posture lookup ------------------------------------------------------------------
    def class_index(self, waist_level: int, u_level: int) -> int:
        return self._class_at[(float(self.waist_levels_m[waist_level]), float(self.u_levels[u_level]))]

    def level_of(self, waist_height_m: float) -> int:
        """Index of the lowest ladder waist height >= ``waist_height_m`` (its body is at least as
        tall: the conservative class for an intermediate height)."""
        k = int(np.searchsorted(self.waist_levels_m, waist_height_m - 1e-6))
        return min(k, len(self.waist_levels_m) - 1)

    # --- rotated tables ------------------------------------------------------------------
    def heading_bin(self, yaw_rad: float) -> int:
        n = self.cfg.heading_bins
        return int(round(yaw_rad / (2 * math.pi / n))) % n

    def table(self, hbin: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(di, dj, tops): integer cell offsets (M,) of the body rotated to heading ``hbin`` and
        the tops (K, M) per class (0 = no body in that cell for that class). Conservative over the
        whole bin: the body is rotated to several headings within +-half a bin, and each rotated
        cell takes the highest top of the heading-frame cells whose square touches it; so a check
        at the bin's heading covers every heading the bin stands for (a turn is covered by its two
        end bins)."""
        if hbin in self._tables:
            return self._tables[hbin]
        half = math.pi / self.cfg.heading_bins
        any_body = (self.images > 0).any(axis=0)
        ii, jj = np.nonzero(any_body)
        xs = (ii - self.half_x) * self.res_m
        ys = (jj - self.half_y) * self.res_m
        keys, vals = [], []
        vals_one = self.images[:, ii, jj]
        for yaw in hbin * 2 * half + np.linspace(-half, half, HEADING_SAMPLES_PER_BIN):
            c, s = math.cos(yaw), math.sin(yaw)
            # each heading-frame cell is a square: its four corners' rotated cells all get its top
            for ox in (-0.49, 0.49):
                for oy in (-0.49, 0.49):
                    px, py = xs + ox * self.res_m, ys + oy * self.res_m
                    wx, wy = c * px - s * py, s * px + c * py
                    di = np.round(wx / self.res_m).astype(np.int64)
                    dj = np.round(wy / self.res_m).astype(np.int64)
                    keys.append(np.stack([di, dj], 1))
                    vals.append(vals_one)
        keys = np.concatenate(keys)
        vals = np.concatenate(vals, axis=1)
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        tops = np.zeros((len(self.classes), len(uniq)), np.float32)
        np.maximum.at(tops.T, inv.reshape(-1), vals.T)
        out = (uniq[:, 0].copy(), uniq[:, 1].copy(), tops)
        self._tables[hbin] = out
        return out

    def bounds_table(self, hbin: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(di, dj, tops, tallest, common): :meth:`table` plus, per cell, the highest top of any
        class (if that fits, every class fits) and the lowest top of the classes that all cover
        the cell (if that does not fit, none does)."""
        key = -1 - hbin
        if key not in self._tables:
            di, dj, tops = self.table(hbin)
            tallest = tops.max(axis=0)
            common = np.where((tops > 0).all(axis=0), tops.min(axis=0), 0.0).astype(np.float32)
            self._tables[key] = (di, dj, tops, tallest, common)
        return self._tables[key]

    def flat_offsets(self, hbin: int, width: int) -> np.ndarray:
        """:meth:`table`'s offsets as offsets into a C-ordered map ``width`` columns wide."""
        key = (hbin, width)
        if key not in self._tables:
            di, dj, _ = self.table(hbin)
            self._tables[key] = (di * width + dj).astype(np.int64)
        return self._tables[key]

    def first_fit(self, free_h: np.ndarray, i: int, j: int, hbin: int, order: np.ndarray) -> int:
        """The first class of ``order`` that fits at padded column (i, j), heading bin ``hbin``
        (-1 if none): one gather, a quick accept (the tallest body of all classes fits) and a
        quick reject (the body every class shares does not), else all classes at once."""
        _, _, tops, tallest, common = self.bounds_table(hbin)
        w = free_h.shape[1]
        h = free_h.ravel().take(self.flat_offsets(hbin, w) + (i * w + j))
        if (h >= tallest).all():
            return int(order[0])
        if (h < common).any():
            return -1
        per = self.sparse(hbin)
        for n, k in enumerate(order):
            if n == LAZY_CLASSES:  # many fail: all the rest at once
                rest = order[n:]
                ok = (h[None, :] >= tops[rest]).all(axis=1)
                return int(rest[int(np.argmax(ok))]) if ok.any() else -1
            m, t = per[k]
            if (h.take(m) >= t).all():
                return int(k)
        return -1

    def sparse(self, hbin: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per class: (indices of its cells in :meth:`table`'s offsets, their tops)."""
        key = ("sparse", hbin)
        if key not in self._tables:
            _, _, tops = self.table(hbin)
            self._tables[key] = [(np.nonzero(tops[k] > 0)[0], tops[k][tops[k] > 0]) for k in range(len(tops))]
        return self._tables[key]

    def fits(self, free_h: np.ndarray, i: int, j: int, hbin: int) -> np.ndarray:
        """(K,) bool: which posture classes fit at map column (i, j) with heading bin ``hbin`` on a
        *padded* free-height map (see :func:`pad_free_height`; ``i, j`` are padded indices)."""
        di, dj, tops = self.table(hbin)
        h = free_h[i + di, j + dj]
        return (h[None, :] >= tops).all(axis=1)

    def summary(self) -> dict:
        return {"classes": len(self.classes), "res_m": self.res_m, "image_cells": list(self.images.shape[1:]),
                "config": to_dict(self.cfg)}


def pad_free_height(free_h: np.ndarray, pad: int, fill: float = 0.0) -> np.ndarray:
    """A free-height map padded by ``pad`` cells of ``fill`` (0 = blocked: outside the map)."""
    return np.pad(np.asarray(free_h, np.float32), pad, constant_values=fill)


def _ladder(env: Envelope, cfg: BodyConfig) -> list[tuple[float, float]]:
    hs = np.linspace(env.standard_waist_height_m, env.lowest_waist_height_m, cfg.waist_levels) \
        if cfg.waist_levels > 1 else np.array([env.standard_waist_height_m])
    n = len(env.width_postures)
    # whole indices of the narrowing path (tabulated postures, no interpolation between arm postures)
    us = np.unique(np.round(np.linspace(0.0, n - 1.0, min(cfg.width_levels, n)))) if n > 1 else np.array([0.0])
    return [(round(float(h), 6), round(float(u), 6)) for h in hs for u in us]


def compute_body_model(robot: RobotConfig, env: Envelope, res_m: float, cfg: BodyConfig = BodyConfig(),
                       env_cfg: EnvelopeConfig = EnvelopeConfig()) -> BodyModel:
    """Pose every class of the ladder and voxelise its collision geometry (a few seconds)."""
    pm = PostureModel(robot, env_cfg)
    reach = 1.2  # half extent of the image [m]: Talos's arms reach < 0.6 m from the feet centre
    half_x = int(math.ceil(reach / res_m))
    half_y = half_x
    classes, images = [], []
    for k, (h, u) in enumerate(_ladder(env, cfg)):
        wp = env.posture_at(u)
        tops = []
        for sl in (cfg.step_length_m, -cfg.step_length_m):
            q, _ = pm.pose(Posture(h, wp.torso_yaw_rad, None, wp.arms, step_length_m=sl))
            pm.pin.forwardKinematics(pm.model, pm.data, q)
            pm.pin.updateGeometryPlacements(pm.model, pm.data, pm.geom_model, pm.geom_data)
            pts = []
            for g, loc in enumerate(pm._pts):
                M = pm.geom_data.oMg[g]
                pts.append(loc @ np.asarray(M.rotation).T + np.asarray(M.translation))
            tops.append(_rasterise(pts, res_m, half_x, half_y))
        raw = np.maximum(tops[0], tops[1])
        body = raw > 0
        xs = (np.nonzero(body.any(axis=1))[0] - half_x) * res_m
        ys = (np.nonzero(body.any(axis=0))[0] - half_y) * res_m
        img = _dilate(raw, res_m, cfg.sway_left_m + cfg.side_margin_m, cfg.sway_right_m + cfg.side_margin_m,
                      cfg.sway_forward_m + cfg.front_margin_m)
        img = np.where(img > 0, img + cfg.height_margin_m, 0.0).astype(np.float32)
        classes.append(PostureClass(k, h, u, round(float(wp.torso_yaw_rad), 6), wp.arms,
                                    round(float(raw.max()), 4),
                                    round(float(2 * max(-ys.min(), ys.max()) + res_m), 4),
                                    round(float(xs.max() - xs.min() + res_m), 4)))
        images.append(img)
    return BodyModel(classes, np.stack(images), res_m, cfg, robot.name)


def _cache_path(robot: RobotConfig, env: Envelope, res_m: float, cfg: BodyConfig, env_cfg: EnvelopeConfig) -> Path:
    blob = json.dumps([BODY_VERSION, to_dict(robot), env.summary(), res_m, to_dict(cfg), to_dict(env_cfg)],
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
                bm = BodyModel(classes, z["images"], float(z["res_m"]), cfg, robot.name)
        except (OSError, ValueError, KeyError, TypeError):  # a stale or broken cache file: recompute
            bm = None
    if bm is None:
        bm = compute_body_model(robot, env, res_m, cfg, env_cfg)
        import io

        buf = io.BytesIO()
        np.savez_compressed(buf, images=bm.images, res_m=np.float64(res_m),
                            classes=np.array(json.dumps([asdict(c) for c in bm.classes])))
        atomic_write_bytes(path, buf.getvalue())
    _BODY_MEMO[path] = bm
    return bm
