"""``plan.png``: the paper's Fig. 13 -- width (top) and height (bottom) of the movable space along
the path (red, from the map), the robot's width and height at each step (green points) and,
when the scene is known, the true obstacle extents (blue boxes)."""

from __future__ import annotations

import io

import numpy as np

from ..formats.plan import Plan
from ..scene import SceneConfig


def step_body_x(plan: Plan) -> np.ndarray:
    """Feet centre after each step (x) [m]."""
    s0 = plan.extra.get("start_state") or {}
    feet = {"left": s0.get("left_x_m", plan.start.x_m), "right": s0.get("right_x_m", plan.start.x_m)}
    out = []
    for s in plan.steps:
        feet[s.swing_foot] = s.foot.x_m
        out.append(0.5 * (feet["left"] + feet["right"]))
    return np.asarray(out)


def fig13_png(profile: dict, plan: Plan, scene: SceneConfig | None = None, title: str = "") -> bytes:
    """Render the figure to PNG bytes. ``profile``: ``x_m``, ``free_width_m``, ``free_height_m``
    (per slice; NaN where unbounded / free a priori)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    x = np.asarray(profile["x_m"])
    fw = np.asarray(profile["free_width_m"], dtype=float)
    fh = np.asarray(profile["free_height_m"], dtype=float)
    bx = step_body_x(plan)
    rw = np.array([np.nan if s.robot_width_m is None else s.robot_width_m for s in plan.steps])
    rh = np.array([np.nan if s.robot_height_m is None else s.robot_height_m for s in plan.steps])
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True, dpi=100)
    for ax, free, robot, label in ((axes[0], fw, rw, "width [m]"), (axes[1], fh, rh, "height [m]")):
        if scene is not None:
            for g in scene.gates:
                x0 = g.distance_m - g.thickness_m / 2
                o = g.opening
                lo = (o.width_m if label.startswith("width") else o.bottom_m + o.height_m) if o else 0.0
                hi = g.width_m if label.startswith("width") else g.height_m
                ax.add_patch(Rectangle((x0, lo), g.thickness_m, hi - lo, color="tab:blue", alpha=0.5,
                                       label="obstacle (true)" if g is scene.gates[0] else None))
                ax.text(g.distance_m, hi, g.name, ha="center", va="bottom", fontsize=7, color="tab:blue")
        ax.plot(x, free, color="tab:red", lw=1.2, label="movable space (map)")
        ax.plot(bx, robot, "o", color="tab:green", ms=3, label="robot (per step)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        finite = np.concatenate([free[np.isfinite(free)], robot[np.isfinite(robot)]])
        top = float(finite.max()) if len(finite) else 2.0
        if scene is not None and scene.gates:
            top = max(top, max(g.width_m if label.startswith("width") else g.height_m for g in scene.gates))
        ax.set_ylim(0, top * 1.15)
        unobs = np.asarray(profile.get("unobserved", np.zeros(len(x), bool)), bool)
        if unobs.any():
            ax.fill_between(x, 0, top * 1.15, where=unobs, color="0.85", step="mid", zorder=0,
                            label="not observed enough" if label.startswith("width") else None)
    if plan.stop is not None:
        for ax in axes:
            ax.axvline(plan.stop.x_m, color="k", ls="--", lw=0.8)
        axes[1].text(plan.stop.x_m, 0.05, " stop", fontsize=8, va="bottom")
    axes[0].legend(loc="lower left", fontsize=7, ncol=4)
    axes[1].set_xlabel("x along the walking axis [m]")
    fig.suptitle(title or f"plan for {plan.robot}: movable space and robot size per step", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
