"""The planner inside a small online loop on a map the mapping stage's NumPy reference builds as
the robot walks (exact depth of the gates scene, views from the planned camera height and neck
pitch): the paper's Sec. V experiment at a coarse grid. Checks the plan against the *true* scene
geometry, not against the map."""

import numpy as np

from voxwalk.geometry import camera_pose, intrinsics
from voxwalk.mapping.grid import GridMap, GridSpec
from voxwalk.mapping.reference import ReferenceAccumulator
from voxwalk.mapping.synthetic import render_depth
from voxwalk.planning.movable import MovableConfig
from voxwalk.planning.planner import PlanConfig, plan_steps, state_after
from voxwalk.robot.envelope import robot_envelope
from voxwalk.scene import gate_summary, load_scene, scene_boxes


def test_online_loop_on_gates_talos():
    scene = load_scene("gates")
    env = robot_envelope("talos")
    boxes = scene_boxes(scene)
    spec = GridSpec.from_bounds((0.0, -1.0, 0.0), (11.0, 1.0, 2.0), 0.04)
    acc = ReferenceAccumulator(spec, band_m=(0.5, 5.0), inf_as_free=True)
    w, h = 160, 122
    K = intrinsics(w, h, env.vfov_rad)
    cfg = PlanConfig(movable=MovableConfig(prior_free_until_m=3.5, p_thd=0.5), max_steps=3)
    st = state_after(plan_steps(GridMap(spec, acc.labels, acc.cnt_o, acc.cnt_v, 0.5), env,
                                PlanConfig(movable=cfg.movable, max_steps=1), (0.0, 0.0)), 0)
    executed, neck = [], None
    for _ in range(80):
        cam_h = env.camera_height_at(st.waist_height_m)
        q = neck if neck is not None else 0.2
        pose = camera_pose(np.array([st.x_m + 0.08, 0.0, cam_h]), 0.0, q)
        acc.integrate(render_depth(K, w, h, pose, boxes, floor_z_m=0.0, max_range_m=12.0), K, pose)
        gm = GridMap(spec, acc.labels, acc.cnt_o, acc.cnt_v, 0.5)
        plan = plan_steps(gm, env, cfg, st)
        moving = [s for s in plan.steps[:-1]] if len(plan.steps) > 1 else []
        if not moving:
            break
        take = moving[:2]
        executed.extend(take)
        neck = take[-1].neck_pitch_rad
        st = state_after(plan, len(take))
    g1, g2, g3 = gate_summary(scene)
    feet = {"left": 0.0, "right": 0.0}
    xs = []
    for s in executed:
        feet[s.swing_foot] = s.foot.x_m
        xs.append(0.5 * (feet["left"] + feet["right"]))
    xs = np.asarray(xs)
    assert xs[-1] > g2["distance_m"] and xs[-1] + env.x_front_m < g3["distance_m"] - g3["thickness_m"] / 2
    # against the true openings: every step whose body overlaps a gate fits its opening
    for g in (g1, g2):
        x0, x1 = g["distance_m"] - g["thickness_m"] / 2, g["distance_m"] + g["thickness_m"] / 2
        under = [s for s, x in zip(executed, xs) if x + env.x_back_m <= x1 and x + env.x_front_m + 0.2 >= x0]
        assert under
        assert max(s.robot_height_m for s in under) <= g["opening_height_m"]
        assert max(s.robot_width_m for s in under) <= g["opening_width_m"]
    assert min(s.waist_height_m for s in executed) < env.standard_waist_height_m - 0.15  # ducked
