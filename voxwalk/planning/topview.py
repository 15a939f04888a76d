"""Top view (x-y) of a walk: the map's free height per column, the footsteps coloured by posture,
the path, the goal and the scene's true obstacles.

:func:`topview_png` draws

* ``free_height_m`` (an ``(nx, ny)`` array over ``extent_m`` = (x_min, x_max, y_min, y_max), the
  centres of the first and last cells): the free height above the floor per map column in grey
  (black = 0 = blocked at the floor, lighter = more head room, white = unbounded ``inf``,
  pink = NaN, i.e. not known);
* each step's landing foot as an oriented 0.22 m x 0.12 m rectangle at its pose (yaw included),
  filled by the step's waist height on a colormap, hatched with a red edge when the arms are
  folded; a short tick from the feet centre shows the torso heading (feet heading + waist twist)
  where the twist is non-zero;
* the path (a line), the goal (a star), the stop (a cross, labelled with ``blocked_kind``);
* the outlines of the scene's solids (:func:`voxwalk.scene.scene_boxes`, projected to x-y) coloured
  by height band: standing on the floor and taller than the robot, low (floor clutter), overhead
  (underside above the floor: beams, slabs, the part of a board above an opening).

:func:`scene_free_height` makes such an array from a scene's exact geometry (for examples, tests
and comparisons with the map's).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np

from ..formats.plan import Step
from ..scene import OrientedBox, SceneConfig, scene_boxes

FOOT_LENGTH_M = 0.22
FOOT_WIDTH_M = 0.12
LOW_TOP_M = 0.6         # a solid whose top is at most this high is "low" (floor clutter)
FLOOR_CONTACT_M = 0.02  # a solid whose underside is at most this high stands on the floor
BANDS = {  # band -> (colour, line style, legend label)
    "full": ("tab:red", "-", "obstacle on the floor (true)"),
    "low": ("tab:brown", "-", f"low obstacle, top <= {LOW_TOP_M} m (true)"),
    "overhead": ("tab:orange", "--", "overhead obstacle, underside above the floor (true)"),
}


def _hull_2d(pts: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of (N, 2) points, Andrew's monotone chain."""
    p = sorted(set(map(tuple, np.round(pts, 9))))
    if len(p) <= 2:
        return np.asarray(p)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.asarray(lower[:-1] + upper[:-1])


def footprint(box: OrientedBox) -> tuple[np.ndarray, float, float]:
    """(hull (K, 2) in x-y, z_min, z_max) of a solid."""
    c = box.corners()
    return _hull_2d(c[:, :2]), float(c[:, 2].min()), float(c[:, 2].max())


def height_band(z_min: float, z_max: float) -> str:
    """``overhead``, ``low`` or ``full`` (see the module doc)."""
    if z_min > FLOOR_CONTACT_M:
        return "overhead"
    return "low" if z_max <= LOW_TOP_M else "full"


def scene_free_height(scene: SceneConfig, extent_m: tuple[float, float, float, float],
                      resolution_m: float = 0.05, off_floor: float = 0.0) -> np.ndarray:
    """Free height above the floor per column of the scene's exact geometry: the lowest
    underside of the solids over a column (0 where one stands on the floor, ``inf`` where none);
    columns off the floor get ``off_floor``. Cell centres from ``extent_m``'s corners on."""
    from matplotlib.path import Path as MplPath

    x0, x1, y0, y1 = extent_m
    xs = np.arange(x0, x1 + 1e-9, resolution_m)
    ys = np.arange(y0, y1 + 1e-9, resolution_m)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    free = np.full(X.shape, np.inf)
    for b in scene_boxes(scene):
        hull, zlo, _ = footprint(b)
        if len(hull) < 3:
            continue
        (ax0, ay0), (ax1, ay1) = hull.min(0), hull.max(0)
        i0, i1 = np.searchsorted(xs, ax0 - 1e-9), np.searchsorted(xs, ax1 + 1e-9)
        j0, j1 = np.searchsorted(ys, ay0 - 1e-9), np.searchsorted(ys, ay1 + 1e-9)
        if i1 <= i0 or j1 <= j0:
            continue
        sub = np.stack([X[i0:i1, j0:j1].ravel(), Y[i0:i1, j0:j1].ravel()], 1)
        inside = MplPath(hull).contains_points(sub, radius=1e-9).reshape(i1 - i0, j1 - j0)
        block = free[i0:i1, j0:j1]
        block[inside] = np.minimum(block[inside], 0.0 if zlo <= FLOOR_CONTACT_M else zlo)
    if scene.floor.enabled:
        (cx, cy), (sx, sy) = scene.floor.center_m, scene.floor.size_m
        on = (np.abs(X - cx) <= sx / 2) & (np.abs(Y - cy) <= sy / 2)
        free[~on] = off_floor
    return free


DPI = 100
AX_MAX_IN = (8.0, 7.0)  # largest axes box (width, height) [in]
AX_MIN_H_IN = 2.5


def figure_layout(box_extent: tuple[float, float, float, float]) -> dict:
    """Fixed layout in inches for a plotted area (x0, x1, y0, y1): ``size_in`` (figure),
    ``ax_in`` (left, bottom, width, height of the map axes), ``cbar_in`` (the two colourbars).
    The PNG is ``round(size_in * DPI)`` pixels."""
    span_x = max(box_extent[1] - box_extent[0], 1e-6)
    span_y = max(box_extent[3] - box_extent[2], 1e-6)
    aw = AX_MAX_IN[0]
    ah = aw * span_y / span_x
    if ah > AX_MAX_IN[1]:
        ah = AX_MAX_IN[1]
        aw = ah * span_x / span_y
    ah = max(ah, AX_MIN_H_IN)  # a long thin area: more y shown (equal aspect, adjustable limits)
    left, bottom, top = 0.8, 0.5 + 0.9, 0.45  # bottom: the x label, then the legend's band
    ax = (left, bottom, aw, ah)
    c0 = left + aw + 0.25
    cbars = ((c0, bottom, 0.18, ah), (c0 + 1.05, bottom, 0.18, ah))
    size = (c0 + 1.05 + 0.18 + 0.85, bottom + ah + top)
    return {"size_in": size, "ax_in": ax, "cbar_in": cbars}


def _feet_centres(steps: Sequence[Step]) -> np.ndarray:
    """Feet centre after each step (x, y); the first step's foot stands for both feet."""
    out, prev = [], None
    for s in steps:
        f = np.array([s.foot.x_m, s.foot.y_m])
        out.append(f if prev is None else 0.5 * (f + prev))
        prev = f
    return np.asarray(out).reshape(-1, 2)


def _fig_axes(fig, rect_in: Sequence[float], size_in: Sequence[float]):
    """Axes at ``rect_in`` (left, bottom, width, height) [in] of a figure of ``size_in`` [in]."""
    W, H = size_in
    return fig.add_axes([rect_in[0] / W, rect_in[1] / H, rect_in[2] / W, rect_in[3] / H])


def _plotted_area(fh: np.ndarray, extent_m: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) of the cells' outer edges, from the first and last cell centres."""
    x0, x1, y0, y1 = map(float, extent_m)
    nx, ny = fh.shape
    dx = (x1 - x0) / max(nx - 1, 1) if nx > 1 else 0.02
    dy = (y1 - y0) / max(ny - 1, 1) if ny > 1 else 0.02
    return (x0 - dx / 2, x1 + dx / 2, y0 - dy / 2, y1 + dy / 2)


def _draw_free_height(fig, ax, cax_in, size_in, fh: np.ndarray, box_extent) -> None:
    """The free height per column in grey with its colourbar (white = inf, pink = NaN)."""
    import matplotlib
    from matplotlib.colors import Normalize

    finite = fh[np.isfinite(fh)]
    h_top = max(2.0, float(finite.max()) if finite.size else 2.0)
    cmap_free = matplotlib.colormaps["Greys_r"].with_extremes(over="white", bad="mistyrose")
    shown = np.where(np.isposinf(fh), h_top * 2, fh)  # inf -> "over" (white); NaN stays "bad"
    cax_free = _fig_axes(fig, cax_in, size_in)
    im = ax.imshow(shown.T, origin="lower", extent=box_extent, cmap=cmap_free,
                   norm=Normalize(0.0, h_top), interpolation="nearest", zorder=0)
    cb1 = fig.colorbar(im, cax=cax_free, extend="max")
    cb1.set_label("free height above the floor (map) [m]; white = unbounded", fontsize=8)


def _draw_scene(ax, scene: SceneConfig) -> list:
    """The outlines of the scene's solids by height band; the legend handles of the bands drawn."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon

    seen = set()
    for b in scene_boxes(scene):
        hull, zlo, zhi = footprint(b)
        if len(hull) < 3:
            continue
        band = height_band(zlo, zhi)
        colour, ls, label = BANDS[band]
        ax.add_patch(Polygon(hull, closed=True, fill=False, edgecolor=colour, linestyle=ls, lw=1.3,
                             zorder=3))
        seen.add(band)
    return [Line2D([], [], color=c, ls=ls, lw=1.3, label=lab) for band, (c, ls, lab) in BANDS.items()
            if band in seen]


def _waist_range_m(steps: Sequence[Step]) -> tuple[float, float]:
    """The waist-height colormap's range: the steps' (at least 2 cm apart, else widened by 5 cm)."""
    waist = np.array([s.waist_height_m for s in steps], dtype=np.float64)
    if not len(waist):
        return 0.7, 1.05
    lo, hi = float(waist.min()), float(waist.max())
    if hi - lo < 0.02:
        lo, hi = lo - 0.05, hi + 0.05
    return lo, hi


def _draw_steps(ax, steps: Sequence[Step], centres: np.ndarray, norm_w, cmap_w) -> tuple[bool, bool]:
    """Each landing foot as an oriented rectangle filled by its waist height (hatched when the arms
    are folded) and the torso heading where the waist twists; (any folded, any twisted)."""
    from matplotlib.patches import Polygon

    hl, hw = FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    any_folded = any_twist = False
    for k, s in enumerate(steps):
        c, sn = math.cos(s.foot.yaw_rad), math.sin(s.foot.yaw_rad)
        R = np.array([[c, -sn], [sn, c]])
        corners = local @ R.T + np.array([s.foot.x_m, s.foot.y_m])
        folded = s.arms == "folded"
        any_folded |= folded
        ax.add_patch(Polygon(corners, closed=True, facecolor=cmap_w(norm_w(s.waist_height_m)),
                             edgecolor="tab:red" if folded else "black", lw=1.2 if folded else 0.5,
                             hatch="////" if folded else None, alpha=0.9, zorder=4))
        if abs(s.torso_yaw_rad) > 1e-3:
            any_twist = True
            a = s.foot.yaw_rad + s.torso_yaw_rad
            p = centres[k]
            ax.plot([p[0], p[0] + 0.18 * math.cos(a)], [p[1], p[1] + 0.18 * math.sin(a)],
                    color="tab:purple", lw=1.4, zorder=5)
    return any_folded, any_twist


def _draw_route(ax, centres: np.ndarray, scene: SceneConfig | None, path_xy_m, goal_xy_m,
                blocked_kind: str | None) -> list:
    """The path, the goal and the stop (at the last feet centre, else the scene's start); their
    legend handles."""
    handles = []
    if path_xy_m is not None:
        pth = np.asarray(path_xy_m, dtype=np.float64).reshape(-1, 2)
        if len(pth):
            (ln,) = ax.plot(pth[:, 0], pth[:, 1], color="tab:blue", lw=1.5, zorder=6, label="path")
            handles.append(ln)
    if goal_xy_m is not None:
        (gl,) = ax.plot([goal_xy_m[0]], [goal_xy_m[1]], marker="*", ms=16, color="gold", mec="black",
                        ls="none", zorder=7, label="goal")
        handles.append(gl)
    if blocked_kind:
        where = centres[-1] if len(centres) else None
        if where is None and scene is not None:
            where = np.asarray(scene.start_xy_m, dtype=np.float64)
        if where is not None:
            (st,) = ax.plot([where[0]], [where[1]], marker="X", ms=11, color="tab:red", mec="white",
                            ls="none", zorder=8, label=f"stop: {blocked_kind}")
            ax.annotate(f"stop: {blocked_kind}", where, xytext=(6, 6), textcoords="offset points",
                        fontsize=8, color="tab:red", zorder=8)
            handles.append(st)
    return handles


def topview_png(free_height_m: np.ndarray, extent_m: tuple[float, float, float, float],
                steps: Sequence[Step], scene: SceneConfig | None = None,
                path_xy_m: np.ndarray | Sequence[Sequence[float]] | None = None,
                goal_xy_m: tuple[float, float] | None = None, blocked_kind: str | None = None,
                title: str = "") -> bytes:
    """Render the top view to PNG bytes (see the module doc). ``extent_m``: (x_min, x_max, y_min,
    y_max) of the first and last cell centres of ``free_height_m`` (nx, ny); ``blocked_kind``: the
    stop kind to mark at the last feet centre (e.g. ``no_path``), or None."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    steps = list(steps)
    fh = np.asarray(free_height_m, dtype=np.float64)
    if fh.ndim != 2:
        raise ValueError(f"free_height_m: expected an (nx, ny) array, got shape {fh.shape}")
    box_extent = _plotted_area(fh, extent_m)
    L = figure_layout(box_extent)
    fig = plt.figure(figsize=L["size_in"], dpi=DPI)
    ax = _fig_axes(fig, L["ax_in"], L["size_in"])
    cb_free, cb_waist = L["cbar_in"] if len(steps) else L["cbar_in"][::-1]  # no steps: no gap
    _draw_free_height(fig, ax, cb_free, L["size_in"], fh, box_extent)
    handles = _draw_scene(ax, scene) if scene is not None else []

    norm_w = Normalize(*_waist_range_m(steps))
    cmap_w = matplotlib.colormaps["viridis"]
    centres = _feet_centres(steps)
    any_folded, any_twist = _draw_steps(ax, steps, centres, norm_w, cmap_w)
    if steps:
        sm = plt.cm.ScalarMappable(norm=norm_w, cmap=cmap_w)
        cb2 = fig.colorbar(sm, cax=_fig_axes(fig, cb_waist, L["size_in"]))
        cb2.set_label("waist height of the step [m]", fontsize=8)
        handles.append(Patch(facecolor=cmap_w(0.7), edgecolor="black", lw=0.5, label="footstep (arms standard)"))
    if any_folded:
        handles.append(Patch(facecolor=cmap_w(0.3), edgecolor="tab:red", hatch="////", label="footstep, arms folded"))
    if any_twist:
        handles.append(Line2D([], [], color="tab:purple", lw=1.4, label="torso heading (waist twist)"))
    handles += _draw_route(ax, centres, scene, path_xy_m, goal_xy_m, blocked_kind)

    ax.set_xlim(box_extent[0], box_extent[1])
    ax.set_ylim(box_extent[2], box_extent[3])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.25, lw=0.5)
    if handles:
        fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(L["ax_in"][0] / L["size_in"][0], 0.02),
                   ncol=3, fontsize=7, frameon=False)
    ax.set_title(title or "top view: movable space, footsteps and true obstacles", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
