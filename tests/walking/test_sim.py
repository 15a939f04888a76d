"""Talos in PyBullet: joint mapping, a short walk end to end, and CLI errors.

The long behaviours (3 m straight, ducking, twist + fold, Fig. 9/10 with and without
compensation) run in ``examples/walk_behaviours.py`` (minutes), which checks their result.json.
"""

import json

import numpy as np
import pytest

from tests.conftest import rrd_entities, rrd_values, run_cli
from voxwalk.formats.plan import Plan, Pose2D, Step
from voxwalk.robot.config import load_robot
from voxwalk.robot.model import load_model
from voxwalk.walking.config import load_walk_config
from voxwalk.walking.pipeline import walk
from voxwalk.walking.spec import spec_to_plan


def test_humanoid_reset_reads_back_the_configuration():
    import pybullet as pb

    from voxwalk.sim.humanoid import Humanoid, add_plane, connect

    robot = load_robot("talos")
    m = load_model(robot)
    cid = connect()
    try:
        add_plane(cid)
        h = Humanoid(cid, m)
        q = m.standard_q()
        q[0] += 0.3
        q[3:7] = [0, 0, np.sin(0.2), np.cos(0.2)]
        q[m.idx_q("torso_1_joint")] = 0.5
        h.reset(q)
        back = h.q()
        assert np.allclose(back, q, atol=1e-6)
        # the base position PyBullet stores is the inertial frame, not the base link
        p, _ = pb.getBasePositionAndOrientation(h.body, physicsClientId=cid)
        assert np.linalg.norm(np.array(p) - q[:3]) > 0.01
        assert h.mass_kg == pytest.approx(m.mass_kg, rel=1e-3)
    finally:
        pb.disconnect(cid)


def test_short_walk_end_to_end(tmp_path):
    robot = load_robot("talos")
    spec = {"format": "voxwalk-walk-spec", "step_length_m": 0.15, "segments": [{"distance_m": 0.45}]}
    plan = spec_to_plan(spec, robot)
    cfg = load_walk_config("talos", overrides={"video": False, "initial_hold_s": 0.8, "final_hold_s": 0.5,
                                               "snapshot_every_s": 3.0})
    res = walk(plan, robot, cfg, tmp_path, progress=False)
    assert not res["fell"] and res["completed"]
    assert res["distance_m"] == pytest.approx(res["planned_distance_m"], abs=0.03)
    assert res["zmp_inside_share"] >= 0.99
    assert res["com_error_rms_m"] < 0.02
    assert res["max_abs_roll_rad"] < 0.05 and res["max_abs_pitch_rad"] < 0.05
    assert res["max_ik_error_m"] < 1e-3
    for f in ("result.json", "summary.json", "log.npz", "config.yaml", "plan.json", "walking_com_zmp.png",
              "snapshots.png"):
        assert (tmp_path / f).is_file(), f
    log = np.load(tmp_path / "log.npz")
    assert log["com_meas_m"].shape == (len(log["t_s"]), 3)
    assert json.loads((tmp_path / "result.json").read_text())["fell"] is False
    _check_walk_recording(tmp_path, plan, robot, log)


def _check_walk_recording(tmp_path, plan, robot, log):
    """``voxwalk walk --rerun``: the walk's log as a Rerun recording, read back with rerun's reader:
    the robot's collision bodies where the simulated robot was, the footsteps, the CoM/ZMP series."""
    from voxwalk.rerun_log import ROBOT_LOG_HZ
    from voxwalk.walking.pipeline import record_walk

    rrd = record_walk(tmp_path.parent / f"{tmp_path.name}.rrd", plan, robot, tmp_path / "log.npz")
    ent = rrd_entities(rrd, timeline="time_s")
    n = ent["/walk/com_m/meas/x"][0]
    duration_s = float(log["t_s"][-1] - log["t_s"][0])
    assert abs(n - duration_s * ROBOT_LOG_HZ) <= 2  # samples at ROBOT_LOG_HZ of simulated time
    for e in ("/walk/com_m/ref/z", "/walk/zmp_m/ref/y", "/walk/zmp_m/meas/x", "/world/robot/base_link_0"):
        assert ent[e][0] == n, e
    bodies = [e for e in ent if e.startswith("/world/robot/")]
    assert len(bodies) == load_model(robot).collision_model.ngeoms
    assert all(ent[e][1]["Mesh3D:vertex_positions"][0] > 0 for e in bodies)  # every body has a mesh (incl. primitives)
    assert ent["/world/steps"][1]["Boxes3D:centers"] == [len(plan.steps)]
    # the base body follows the simulated base; the left ankle ends over the last left foot reference
    t_end, base = rrd_values(rrd, "/world/robot/base_link_0", "Transform3D:translation", "time_s")[-1]
    k = int(np.argmin(np.abs(log["t_s"] - t_end.total_seconds())))
    assert np.allclose(base[0], log["base_m"][k], atol=1e-5)
    ankle = rrd_values(rrd, "/world/robot/leg_left_6_link_0", "Transform3D:translation", "time_s")[-1][1][0]
    assert np.linalg.norm(np.array(ankle[:2]) - log["left_foot_ref"][-1][:2]) < 0.02


def test_cli_rejects_bad_plans(tmp_path):
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps({"format": "voxwalk-plan", "version": 99, "steps": []}))
    proc = run_cli("walk", str(bad), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "version" in proc.stderr
    plan = Plan("talos", Pose2D(0, 0), 1.019,
                (Step(0, "left", Pose2D(0.2, 0.085), 0.8, 0.2, 0.55),))
    plan.save(tmp_path / "low.json")
    proc = run_cli("walk", str(tmp_path / "low.json"), "--out", str(tmp_path / "o2"))
    assert proc.returncode == 2 and "steps[0]" in proc.stderr and "waist_height_m" in proc.stderr
    for rrd, why in (("w.txt", "expected a file name ending in .rrd"), ("o3/w.rrd", "inside --out")):
        proc = run_cli("walk", "configs/walk/straight_3m.yaml", "--out", str(tmp_path / "o3"), "--rerun",
                       str(tmp_path / rrd))
        assert proc.returncode == 2 and why in proc.stderr and not (tmp_path / "o3").exists(), proc.stderr


def test_contacts_with_scene_bodies_and_clearance():
    import pybullet as pb

    from voxwalk.sim.humanoid import Humanoid, add_plane, connect
    from voxwalk.sim.monitor import ContactAccumulator, min_clearance

    robot = load_robot("talos")
    m = load_model(robot)
    cid = connect()
    try:
        floor = add_plane(cid)
        h = Humanoid(cid, m)
        q = m.standard_q()
        h.reset(q)
        # a box touching the right hand, another 0.5 m in front of the robot
        hand = m.frame_pose(q, "arm_right_7_link")[:3, 3]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.05, 0.05, 0.05], physicsClientId=cid)
        touching = pb.createMultiBody(0, col, basePosition=(hand + [0, 0, 0.0]).tolist(), physicsClientId=cid)
        far = pb.createMultiBody(0, col, basePosition=[0.8, 0.0, 1.0], physicsClientId=cid)
        acc = ContactAccumulator(cid, h.body, h.link_names, h.foot_links, {floor}, {touching: "box_a", far: "box_b"})
        for _ in range(20):
            h.command(q)
            pb.stepSimulation(physicsClientId=cid)
            acc.add()
        st = acc.state()
        assert any(body == "box_a" for _, body in st.scene_contacts)
        assert not any(body == "box_b" for _, body in st.scene_contacts)
        assert all(link.startswith("arm_right") for link, _ in st.scene_contacts)
        d = min_clearance(cid, h.body, [far])
        assert 0.3 < d < 0.75
    finally:
        pb.disconnect(cid)


def test_walk_session_takes_steps_while_walking():
    """The online use: start with two steps, add the rest while the robot walks."""
    from dataclasses import replace

    from voxwalk.walking.pipeline import WalkSession

    robot = load_robot("talos")
    full = spec_to_plan({"format": "voxwalk-walk-spec", "step_length_m": 0.15, "segments": [{"distance_m": 0.3}]},
                        robot)
    cfg = load_walk_config("talos", overrides={"initial_hold_s": 0.8, "final_hold_s": 0.3})
    first = replace(full, steps=full.steps[:2])
    session = WalkSession(first, robot, cfg, None, progress=False, write_outputs=False)
    while session.t_s < 2.0 and session.step():
        pass
    session.add_steps(full.steps[2:])
    while session.step():
        pass
    res = session.finish()
    assert not res["fell"] and res["completed"]
    assert res["distance_m"] == pytest.approx(0.3, abs=0.03)
    assert res["steps"] == len(full.steps)
    from voxwalk.errors import VoxwalkError

    with pytest.raises(VoxwalkError, match="max_step_length_m"):
        bad = replace(full.steps[-1], foot=replace(full.steps[-1].foot, x_m=5.0))
        WalkSession(replace(full, steps=(bad,)), robot, cfg, None, progress=False, write_outputs=False)
