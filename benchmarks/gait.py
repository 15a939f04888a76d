"""Step limits and real body sway of the walker, per step type and posture (PyBullet, headless).

    .venv/bin/python benchmarks/gait.py [--write] [--quick] [--steps 6]

For each step type (forward, backward, side, turn in place) and posture (standard waist, the
lowest safe waist ``min_waist_height_m``, and twisted 1.1 rad + folded arms) it walks short
hand-written plans with :class:`voxwalk.walking.pipeline.WalkSession` over a ladder of step sizes,
from small to large, and stops a ladder at the first failure. A run passes when the plan is
accepted (no kinematic refusal), the robot does not fall, completes the pattern, the measured
ZMP is inside the support polygon >= 99 % of the ticks with a ZMP (from the first step of the
ladder's kind on: the twisted posture's two in-place transition steps before it are reported apart,
``zmp_inside_share_all``), and both soles end within 3 cm / 0.05 rad of their planned last poses
(no slipping). Side steps and turns go to the left (mirror left/right for the other side). The walker's own foot-distance check
(``max_step_length_m``) is lifted to 0.8 m here so that the dynamic limit is what is measured.

Reliable limit of a ladder = the largest size that passed together with every smaller size;
recommended limit = ``SAFETY`` (0.8) x the reliable limit, also capped by the walker's
``max_step_length_m`` check (the landing foot's distance to the support foot).

Sway, per control tick (5 ms), against the ideal body pose between the planned feet: the mid
point of the two sole references (the swing foot on its planned trajectory) and their mean yaw
(heading). In that heading frame: the measured pelvis (base) position, and the extents of the
upper body (pelvis, torso, arms, head: the URDF's collision geometry posed by Pinocchio at the
measured configuration, legs excluded since the planner knows the feet) compared with the same
posture standing still (:class:`voxwalk.robot.envelope.PostureModel`, feet centred). Reported as
max deviations to the left, right, forward and back (m, >= 0 means beyond the static extent),
over the walked sizes up to the recommended limit. Also: the forward-step limit against the waist
height from the walker's kinematic check alone (open-loop pattern + leg IK, no physics).
About 10-15 minutes on 2 busy cores (``--quick``: every other ladder size).

Baseline (same run): the same posture standing still, against which the body extents are compared.
Prints a table, then one JSON line (last line). ``--write`` writes configs/robots/talos_gait.yaml
(limits after the safety factor, sway + ``SWAY_MARGIN_M``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAFETY = 0.8            # recommended step limit = SAFETY x the largest reliably walked size
SWAY_MARGIN_M = 0.01    # added to every measured sway when writing the YAML
TWIST_RAD = 1.1         # the twisted posture (as configs/walk/twist_fold.yaml)
N_PREFIX = 2            # in-place steps that bring in a non-standard upper body before the ladder

LADDERS = {
    "forward": [0.20, 0.25, 0.30, 0.35, 0.40],
    "backward": [0.10, 0.20, 0.30, 0.40],
    "side": [0.05, 0.10, 0.15, 0.20, 0.25, 0.30],
    "turn": [0.15, 0.30, 0.45, 0.60, 0.75],
}
# twisted + folded: short ladders (each walk has two in-place steps more)
TWIST_LADDERS = {
    "forward": [0.10, 0.20, 0.25],
    "backward": [0.05, 0.10, 0.15],
    "side": [0.05, 0.10],
    "turn": [0.10, 0.25, 0.35],
}
# at the lowest waist the back ankle's pitch limit allows only short forward/backward steps
LOW_LADDERS = {**LADDERS, "forward": [0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30],
               "backward": [0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30]}
# forward-step limit against the waist height, from the walker's own kinematic check (the pattern
# and leg IK run open loop over a 4-step plan, no physics): bisection on a 0.025 m grid
KIN_WAISTS = [0.70, 0.75, 0.80, 0.85, 0.90, 0.95, None]  # None = the standard waist
KIN_GRID = [round(0.025 * k, 3) for k in range(1, 19)]  # 0.025 .. 0.45 m


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def build_plan(kind: str, size: float, posture: dict, n_steps: int, half_w: float):
    """Plan of ``n_steps`` steps of one kind and size (m or rad), starting at the origin facing +x,
    left foot first (side steps and turns go to the left); ``N_PREFIX`` in-place steps first for
    a twisted posture. Returns (plan, index of the first ladder step)."""
    from voxwalk.formats.plan import Plan, Pose2D, Step

    z = posture["waist_height_m"]
    kw = dict(single_support_s=0.8, double_support_s=0.2, waist_height_m=z, torso_yaw_rad=posture["torso_yaw_rad"],
              arms=posture["arms"])
    feet = {"left": np.array([0.0, half_w]), "right": np.array([0.0, -half_w])}
    steps: list = []

    def add(side: str, xy, yaw: float, length: float = 0.0) -> None:
        steps.append(Step(index=len(steps), swing_foot=side, foot=Pose2D(float(xy[0]), float(xy[1]), float(yaw)),
                          step_length_m=float(length), **kw))
        feet[side] = np.asarray(xy, float)

    n_pre = N_PREFIX if posture["torso_yaw_rad"] != 0.0 or posture["arms"] != "standard" else 0
    for k in range(n_pre):
        side = "left" if k % 2 == 0 else "right"
        add(side, feet[side], 0.0)
    side = "left"
    if kind in ("forward", "backward"):
        d = size if kind == "forward" else -size
        x = 0.0
        for _ in range(n_steps):
            x += d
            add(side, (x, feet[side][1]), 0.0, abs(d))
            side = "right" if side == "left" else "left"
        add(side, (x, feet[side][1]), 0.0)  # closing step: feet together
    elif kind == "side":
        for k in range(n_steps):  # left foot out by `size`, right foot follows
            add(side, feet[side] + np.array([0.0, size]), 0.0, size)
            side = "right" if side == "left" else "left"
        if n_steps % 2:
            add(side, feet[side] + np.array([0.0, size]), 0.0, size)
    elif kind == "turn":
        yaw = 0.0
        for k in range(n_steps):  # each pair turns by `size` about the feet centre (left foot first)
            if side == "left":
                yaw += size
            off = np.array([0.0, half_w if side == "left" else -half_w])
            add(side, _rot(yaw) @ off, yaw)
            side = "right" if side == "left" else "left"
        if n_steps % 2:
            add(side, _rot(yaw) @ np.array([0.0, -half_w]), yaw)
    else:
        raise ValueError(kind)
    return Plan(robot="talos", start=Pose2D(0.0, 0.0, 0.0), initial_waist_height_m=z, steps=tuple(steps),
                extra={"name": f"gait {kind} {size}"}), n_pre


class UpperBody:
    """Collision-geometry points of everything but the legs, posed by Pinocchio."""

    def __init__(self, pm):
        self.pm = pm
        names = pm.model.names
        self.keep = [k for k, g in enumerate(pm.geom_model.geometryObjects)
                     if not names[g.parentJoint].startswith("leg_")]

    def points(self, q: np.ndarray) -> np.ndarray:
        pm = self.pm
        pin = pm.pin
        pin.forwardKinematics(pm.model, pm.data, q)
        pin.updateGeometryPlacements(pm.model, pm.data, pm.geom_model, pm.geom_data)
        out = []
        for k in self.keep:
            M = pm.geom_data.oMg[k]
            out.append(pm._pts[k] @ np.asarray(M.rotation).T + np.asarray(M.translation))
        return np.concatenate(out)


def static_extents(pm, ub: UpperBody, posture: dict) -> np.ndarray:
    """(x_min, x_max, y_min, y_max) of the upper body standing still in the posture, feet centred."""
    from voxwalk.robot.envelope import Posture

    q, _ = pm.pose(Posture(posture["waist_height_m"], posture["torso_yaw_rad"], None, posture["arms"]))
    p = ub.points(q)
    return np.array([p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()])


def run_case(kind, size, posture, n_steps, robot, cfg, pm, ub, half_w, static) -> dict:
    from voxwalk.errors import VoxwalkError
    from voxwalk.walking.pipeline import WalkSession, sole_poses

    plan, n_pre = build_plan(kind, size, posture, n_steps, half_w)
    t0 = time.perf_counter()
    try:
        s = WalkSession(plan, robot, cfg, None, progress=False, write_outputs=False)
    except VoxwalkError as e:
        return {"ok": False, "refused": str(e), "wall_s": time.perf_counter() - t0}
    pel, ext = [], []
    try:
        while True:
            going = s.step()
            log = s.log
            if log["step_index"][-1] >= n_pre or (n_pre == 0) or log["step_index"][-1] < 0 and len(pel):
                lf, rf = np.asarray(log["left_foot_ref"][-1]), np.asarray(log["right_foot_ref"][-1])
                mid = 0.5 * (lf[:2] + rf[:2])
                yaw = math.atan2(math.sin(lf[3]) + math.sin(rf[3]), math.cos(lf[3]) + math.cos(rf[3]))
                Rt = _rot(yaw).T
                q = s.q_meas
                pel.append(Rt @ (q[:2] - mid))
                p = (ub.points(q)[:, :2] - mid) @ Rt.T
                ext.append([p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()])
            if not going:
                break
        soles = sole_poses(s.model, s.q_meas)
    finally:
        res = s.finish()
    # planned last poses of both soles
    last = {}
    for st in plan.steps:
        last[st.swing_foot] = (st.foot.x_m, st.foot.y_m, st.foot.yaw_rad)
    slip = 0.0
    yaw_err = 0.0
    for j, side in enumerate(("left", "right")):
        if side in last:
            slip = max(slip, math.hypot(soles[j][0] - last[side][0], soles[j][1] - last[side][1]))
            yaw_err = max(yaw_err, abs(math.remainder(soles[j][2] - last[side][2], 2 * math.pi)))
    pel, ext = np.asarray(pel), np.asarray(ext)
    # ZMP inside over the ladder's steps (from the first ladder step to the end): a twisted posture's
    # in-place transition steps are judged separately (zmp_inside_share_all)
    a = s.arrays
    has = np.all(np.isfinite(a["zmp_meas_m"]), axis=1)
    win = has.copy()
    if n_pre:
        win &= np.arange(len(has)) >= np.argmax(a["step_index"] >= n_pre)
    zmp_in = float(np.mean(a["zmp_inside"][win])) if win.any() else 0.0
    ok = (not res["fell"]) and res["completed"] and zmp_in >= 0.99 and slip <= 0.03 and yaw_err <= 0.05
    out = {"ok": bool(ok), "fell": res["fell"], "fall_cause": res["fall_cause"], "completed": res["completed"],
           "zmp_inside_share": round(zmp_in, 4), "zmp_inside_share_all": round(res["zmp_inside_share"], 4),
           "zmp_min_margin_m": res["zmp_min_margin_m"],
           "slip_m": round(slip, 4), "yaw_err_rad": round(yaw_err, 4), "wall_s": round(time.perf_counter() - t0, 1),
           "simulated_s": res["simulated_s"]}
    if len(pel):
        out["pelvis"] = {"left_m": float(pel[:, 1].max()), "right_m": float(-pel[:, 1].min()),
                         "forward_m": float(pel[:, 0].max()), "back_m": float(-pel[:, 0].min())}
        out["body"] = {"left_m": float(ext[:, 3].max() - static[3]), "right_m": float(static[2] - ext[:, 2].min()),
                       "forward_m": float(ext[:, 1].max() - static[1]), "back_m": float(static[0] - ext[:, 0].min())}
    return out


def recommended(pname: str, kind: str, reliable, cfg0, half_w: float):
    """SAFETY x the reliable size, capped by the walker's foot-distance check; None if none passed."""
    if reliable is None:
        return None
    rec = SAFETY * reliable
    if kind in ("forward", "backward"):
        rec = min(rec, math.sqrt(max(cfg0.max_step_length_m**2 - (2 * half_w) ** 2, 0.0)))
    if kind == "side":
        rec = min(rec, cfg0.max_step_length_m - 2 * half_w)
    return rec


def kinematic_forward_limit(z: float, robot, cfg, half_w: float) -> float:
    """Largest forward step on KIN_GRID that the walker's kinematic check accepts at waist ``z``
    (0 if none); assumes that a longer step fails where a shorter one does."""
    from voxwalk.errors import VoxwalkError
    from voxwalk.robot.model import load_model
    from voxwalk.walking.wholebody import initial_stance, kinematic_check

    model = load_model(robot)
    post = {"waist_height_m": z, "torso_yaw_rad": 0.0, "arms": "standard"}

    def ok(size: float) -> bool:
        plan, _ = build_plan("forward", size, post, 4, half_w)
        left, right, z0 = initial_stance(model, plan)
        try:
            kinematic_check(model, cfg, plan.steps, left, right, z0, None)
            return True
        except VoxwalkError:
            return False

    lo, hi = -1, len(KIN_GRID)  # KIN_GRID[lo] passes (or lo = -1), KIN_GRID[hi] fails (or hi = len)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ok(KIN_GRID[mid]):
            lo = mid
        else:
            hi = mid
    return KIN_GRID[lo] if lo >= 0 else 0.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="write configs/robots/talos_gait.yaml")
    ap.add_argument("--quick", action="store_true", help="every other ladder size only")
    ap.add_argument("--steps", type=int, default=6, help="steps per walk (plus a closing step)")
    ap.add_argument("--only", action="append", help="step types to run (forward backward side turn)")
    ap.add_argument("--postures", default="standard,ducked,twisted_folded")
    ap.add_argument("--no-kinematic", action="store_true", help="skip the forward-limit-vs-waist table")
    ap.add_argument("--json-out", type=Path, help="also write the full results here")
    args = ap.parse_args()

    from voxwalk.robot.config import load_robot
    from voxwalk.robot.envelope import PostureModel
    from voxwalk.walking.config import load_walk_config

    robot = load_robot("talos")
    cfg0 = load_walk_config("talos", overrides={"video": False})
    # the walker's foot-distance check is lifted so that the dynamic limit is measured; shorter
    # standing phases (0.3 s instead of 1.0/1.5 s) keep the runs short
    cfg = load_walk_config("talos", overrides={"video": False, "max_step_length_m": 0.8, "initial_hold_s": 0.3,
                                               "final_hold_s": 0.5})
    pm = PostureModel(robot)
    ub = UpperBody(pm)
    half_w = 0.5 * (pm.sole_y["left"] - pm.sole_y["right"])
    z_std = pm.std_waist_height_m
    postures = {"standard": {"waist_height_m": z_std, "torso_yaw_rad": 0.0, "arms": "standard"},
                "ducked": {"waist_height_m": cfg.min_waist_height_m, "torso_yaw_rad": 0.0, "arms": "standard"},
                "twisted_folded": {"waist_height_m": z_std, "torso_yaw_rad": TWIST_RAD, "arms": "folded"}}
    postures = {k: postures[k] for k in args.postures.split(",")}
    kinds = args.only or ["forward", "backward", "side", "turn"]
    quick = lambda lad: {k: v[::2] for k, v in lad.items()} if args.quick else lad
    t_all = time.perf_counter()
    results: dict = {}
    for pname, post in postures.items():
        static = static_extents(pm, ub, post)
        for kind in kinds:
            sizes = quick({"ducked": LOW_LADDERS, "twisted_folded": TWIST_LADDERS}.get(pname, LADDERS))[kind]
            rows = []
            for size in sizes:
                r = run_case(kind, size, post, args.steps, robot, cfg, pm, ub, half_w, static)
                r["size"] = size
                rows.append(r)
                print(f"  {pname:15s} {kind:8s} {size:5.3f}: {'ok ' if r['ok'] else 'FAIL'} "
                      + (r.get("refused", "") or f"fell={r['fell']} zmp_in={r['zmp_inside_share']:.3f} "
                                               f"(whole walk {r['zmp_inside_share_all']:.3f}) "
                         f"slip={r['slip_m']:.3f} yaw_err={r['yaw_err_rad']:.3f}") + f" ({r['wall_s']} s)",
                      file=sys.stderr, flush=True)
                if not r["ok"]:
                    break
            reliable = None
            for r in rows:
                if not r["ok"]:
                    break
                reliable = r["size"]
            # sway of the sizes a planner may use: walked (no fall, completed) and at most the
            # recommended limit, or the smallest size if none is that small, or every walked size
            # where none passed
            rec = recommended(pname, kind, reliable, cfg0, half_w)
            walked = [r for r in rows if "pelvis" in r and not r["fell"] and r["completed"]]
            sway_rows = walked if rec is None else [r for r in walked if r["size"] <= max(rec, sizes[0]) + 1e-9]
            sway = None
            if sway_rows:
                sway = {part: {k: max(r[part][k] for r in sway_rows) for k in sway_rows[0][part]}
                        for part in ("pelvis", "body")}
            results[(pname, kind)] = {"runs": rows, "reliable": reliable, "sway": sway, "recommended": rec,
                                      "sway_sizes": [r["size"] for r in sway_rows],
                                      "failed_at": rows[-1]["size"] if not rows[-1]["ok"] else None}
    kin = []
    if not args.no_kinematic:
        for z in KIN_WAISTS:
            z = z_std if z is None else z
            kin.append((round(z, 3), kinematic_forward_limit(z, robot, cfg, half_w)))
            print(f"  kinematic forward limit at waist {z:.3f} m: {kin[-1][1]:.3f} m", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t_all

    # table
    hdr = (f"{'posture':15s} {'step':8s} {'reliable':>8s} {'fail at':>7s} {'rec.':>6s} | "
           f"{'pelvis L/R/F/B [m]':>27s} | {'upper body beyond static L/R/F/B [m]':>36s}")
    print(hdr)
    print("-" * len(hdr))
    cap_fwd = math.sqrt(max(cfg0.max_step_length_m**2 - (2 * half_w) ** 2, 0.0))
    summary = {}
    for (pname, kind), v in results.items():
        rec = v["recommended"]
        sw = v["sway"]
        f = lambda d: "/".join(f"{d[k]:.3f}" for k in ("left_m", "right_m", "forward_m", "back_m"))
        top = v["failed_at"] is None  # passed the whole ladder: a lower bound
        rel = "-" if v["reliable"] is None else (">=" if top else "") + f"{v['reliable']:.3f}"
        fail = "-" if v["failed_at"] is None else f"{v['failed_at']:.3f}"
        print(f"{pname:15s} {kind:8s} {rel:>8s} {fail:>7s} "
              f"{(f'{rec:.3f}' if rec is not None else '-'):>6s} | {f(sw['pelvis']) if sw else '-':>27s} | "
              f"{f(sw['body']) if sw else '-':>36s}")
        summary[f"{pname}.{kind}"] = {"reliable": v["reliable"], "whole_ladder_passed": top,
                                      "failed_at": v["failed_at"], "recommended": rec,
                                      "sway": sw, "sway_sizes": v["sway_sizes"],
                                      "tested": [r["size"] for r in v["runs"]]}
    if kin:
        print("forward step limit of the kinematic check (open-loop pattern + leg IK, 4 steps; no physics):")
        print("  waist [m]      " + " ".join(f"{z:6.3f}" for z, _ in kin))
        print("  max step [m]   " + " ".join(f"{v:6.3f}" for _, v in kin))
    units = ("sizes: forward/backward in m (landing foot ahead of/behind the support foot), side in m (outer "
             "foot's sideways move), turn in rad (foot yaw change per step); sway over the walked sizes <= rec.")
    print(units)
    print(f"total wall time {wall:.0f} s; safety factor {SAFETY}; forward cap from max_step_length_m "
          f"{cfg0.max_step_length_m} m: {cap_fwd:.3f} m")
    if args.json_out:
        args.json_out.write_text(json.dumps({f"{a}.{b}": v for (a, b), v in results.items()}, indent=1,
                                            default=float))
    if args.write:
        path = write_yaml(summary, postures, half_w, cfg0, " ".join(sys.argv[1:]), kin)
        print(f"wrote {path}", file=sys.stderr)
    print(json.dumps({"benchmark": "gait", "wall_s": round(wall, 1), "safety_factor": SAFETY,
                      "steps_per_walk": args.steps,
                      "kinematic_forward_limit_by_waist": kin, "results": summary}, default=float))
    return 0


def write_yaml(summary: dict, postures: dict, half_w: float, cfg0, argv: str, kin: list) -> Path:
    import yaml

    def lim(kind: str, posture: str) -> float:
        s = summary.get(f"{posture}.{kind}")
        return round(float(s["recommended"]), 3) if s and s["recommended"] is not None else 0.0

    by_posture = {}
    for p in ("standard", "ducked", "twisted_folded"):
        if p in postures:
            by_posture[p] = {"waist_height_m": round(postures[p]["waist_height_m"], 3),
                             "torso_yaw_rad": postures[p]["torso_yaw_rad"], "arms": postures[p]["arms"],
                             "max_forward_step_m": lim("forward", p), "max_backward_step_m": lim("backward", p),
                             "max_side_step_m": lim("side", p), "max_turn_step_rad": lim("turn", p)}
    sway: dict = {}
    for key, s in summary.items():
        pname, kind = key.split(".")
        if s["sway"] is None:
            continue
        sway.setdefault(kind, {})[pname] = {
            f"{part}_{k}": round(max(0.0, s["sway"][part][k]) + SWAY_MARGIN_M, 3)
            for part in ("pelvis", "body") for k in ("left_m", "right_m", "forward_m", "back_m")}
    top = {k: min(v[k] for v in by_posture.values()) for k in
           ("max_forward_step_m", "max_backward_step_m", "max_side_step_m", "max_turn_step_rad")}
    doc = {"robot": "talos", **top, "nominal_feet_spread_m": round(2 * half_w, 3), "min_feet_spread_m": 0.10,
           "safety_factor": SAFETY, "sway_margin_m": SWAY_MARGIN_M, "limits_by_posture": by_posture,
           "max_forward_step_by_waist": [[z, round(SAFETY * v, 3)] for z, v in kin], "sway": sway}
    head = (f"# Talos gait limits and sway, measured in PyBullet by\n"
            f"#   .venv/bin/python benchmarks/gait.py {argv}\n"
            f"# (written by --write; do not edit by hand). Step limits = {SAFETY} x the largest size walked\n"
            f"# reliably (it and every smaller size passed), capped by the walker's max_step_length_m\n"
            f"# ({cfg0.max_step_length_m} m foot-to-foot); the top-level limits hold for every posture (min).\n"
            f"# turn: foot yaw change per step [rad] (turn in place, left foot first). Sway [m]: max deviation\n"
            f"# in the heading frame of the pelvis from the mid-feet point, and of the upper body beyond its\n"
            f"# static extent, plus {SWAY_MARGIN_M} m; min_feet_spread_m is the walker's 0.10 m collision check.\n"
            f"# max_forward_step_by_waist: [waist m, {SAFETY} x the longest forward step its kinematic check\n"
            f"# accepts] (open-loop pattern + leg IK, no physics; the dynamic limits above also apply).\n"
            f"# Loaded by voxwalk.robot.gait.load_gait('talos').\n")
    path = ROOT / "configs" / "robots" / "talos_gait.yaml"
    from voxwalk.formats.atomic import atomic_write_text

    atomic_write_text(path, head + yaml.safe_dump(doc, sort_keys=False))
    return path


if __name__ == "__main__":
    sys.exit(main())
