"""voxwalk.sim.raycast: the ray-casting renderer against PyBullet's TinyRenderer, scene updates."""

import dataclasses

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.geometry import look_at
from voxwalk.robot.config import CameraSpec
from voxwalk.scene import Floor, SceneConfig, StaticRobot, load_scene
from voxwalk.sim.camera import RenderSettings, raycaster, render_view
from voxwalk.sim.world import build_world

CAM = CameraSpec(width_px=320, height_px=240, vfov_deg=50.0)


@pytest.fixture(scope="module")
def gates_with_robot():
    scene = dataclasses.replace(load_scene("gates"), robots=(StaticRobot(xy_m=(2.0, 0.3), yaw_rad=2.5),))
    w = build_world(scene)
    yield w
    w.close()


def test_raycast_reproduces_tinyrenderer_images(gates_with_robot):
    """Same textures (texel for texel), colours, lighting and depth as TinyRenderer once the
    ray-caster samples where TinyRenderer does (half a pixel off the centres: u - 0.5, v + 0.5)."""
    w = gates_with_robot
    T = look_at([0.0, 0.0, 1.5], [2.0, 0.3, 0.9])  # the robot, the floor and gate 1 in view
    s = RenderSettings(renderer="tiny")
    rgb_t, z_t = render_view(w.client_id, CAM, T, s)
    K = CAM.K.copy()
    K[0, 2] += 0.5
    K[1, 2] -= 0.5
    rgb_r, z_r = raycaster(w.client_id).render(K, CAM.width_px, CAM.height_px, T, s.near_m, s.far_m,
                                               s.light_direction, s.ambient, s.diffuse)
    assert rgb_r.shape == rgb_t.shape and rgb_r.dtype == np.uint8 and z_r.dtype == np.float32
    hit_t, hit_r = np.isfinite(z_t), np.isfinite(z_r)
    assert 0.5 < hit_t.mean() < 0.99 and np.mean(hit_t == hit_r) > 0.995
    both = hit_t & hit_r
    assert np.percentile(np.abs(z_t[both] - z_r[both]), 99) < 1e-3
    same = np.abs(rgb_t.astype(int) - rgb_r.astype(int)).max(-1) <= 1
    assert same.mean() > 0.99
    robot_px = both & (np.abs(rgb_t.astype(int) - rgb_t[..., :1]).max(-1) > 30)  # the orange grippers
    assert robot_px.sum() > 50 and same[robot_px].mean() > 0.95


def test_scene_is_rebuilt_only_when_a_link_moves_or_a_body_comes():
    import pybullet as p

    from voxwalk.robot.config import load_robot
    from voxwalk.robot.model import pybullet_urdf

    w = build_world(SceneConfig(floor=Floor(enabled=True), robots=(StaticRobot(xy_m=(0.0, 0.0)),)))
    try:
        cid, bid = w.client_id, w.robot_ids["robot0"]
        T = look_at([2.5, 0.0, 1.2], [0.0, 0.0, 0.9])
        r = raycaster(cid)
        z0 = render_view(cid, CAM, T)[1]
        for _ in range(2):
            assert np.array_equal(render_view(cid, CAM, T)[1], z0)
        assert r.stats["builds"] == 1 and r.stats["renders"] == 3
        names = {p.getJointInfo(bid, j, physicsClientId=cid)[1].decode(): j
                 for j in range(p.getNumJoints(bid, physicsClientId=cid))}
        p.resetJointState(bid, names["arm_left_1_joint"], -1.2, physicsClientId=cid)  # swing the left arm
        z1 = render_view(cid, CAM, T)[1]
        assert r.stats["builds"] == 2
        both = np.isfinite(z0) & np.isfinite(z1)
        changed = (np.isfinite(z0) != np.isfinite(z1)) | (np.abs(np.where(both, z1, 0) - np.where(both, z0, 0)) > 0.01)
        assert changed.sum() > 200
        # a body loaded after the first render (e.g. the walking robot) is found and drawn
        p.loadURDF(str(pybullet_urdf(load_robot("talos"))), [1.0, 1.0, 1.0], useFixedBase=True, physicsClientId=cid)
        z2 = render_view(cid, CAM, look_at([2.5, 1.0, 1.2], [1.0, 1.0, 0.9]))[1]
        assert r.stats["builds"] == 3 and np.mean(np.isfinite(z2) & (z2 < 2.0)) > 0.05
    finally:
        w.close()


def test_in_memory_visual_mesh_is_refused_with_one_line():
    import pybullet as p

    cid = p.connect(p.DIRECT)
    try:
        vis = p.createVisualShape(p.GEOM_MESH, vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], indices=[0, 1, 2],
                                  physicsClientId=cid)
        p.createMultiBody(0, -1, vis, physicsClientId=cid)
        with pytest.raises(VoxwalkError, match="built in memory cannot be ray-cast.*renderer 'tiny'"):
            render_view(cid, CAM, look_at([0.3, -1.5, 1.0], [0.3, 0.3, 0.0]))
        rgb, z = render_view(cid, CAM, look_at([0.3, -1.5, 1.0], [0.3, 0.3, 0.0]), RenderSettings(renderer="tiny"))
        assert np.isfinite(z).any()  # the fallback draws it
    finally:
        p.disconnect(cid)


def test_unknown_renderer_is_refused():
    from voxwalk.config import FieldError

    with pytest.raises(FieldError, match="renderer: expected raycast or tiny, got 'opengl'"):
        RenderSettings(renderer="opengl")


def test_parts_outside_the_view_are_culled_without_changing_the_image():
    """Only parts whose bounding sphere meets the camera's frustum go into the scene: the image
    is the same as with every part in, and motion out of view causes no rebuild."""
    import pybullet as p

    w = build_world(SceneConfig(floor=Floor(enabled=True), robots=(StaticRobot(xy_m=(0.0, 0.0)),)))
    try:
        cid, bid = w.client_id, w.robot_ids["robot0"]
        T = look_at([1.2, -0.6, 0.5], [0.0, 0.1, 0.25])  # the feet and shins, not the arms or head
        s = RenderSettings()
        r = raycaster(cid)
        rgb, z = render_view(cid, CAM, T, s)
        culled = r.stats["triangles"]
        full = r.snapshot(None, s.near_m, s.far_m)  # every part, no culling
        assert r.stats["triangles"] > culled + 10_000
        rgb_f, z_f = full.render(CAM.K, CAM.width_px, CAM.height_px, T, s.near_m, s.far_m, s.light_direction,
                                 s.ambient, s.diffuse)
        assert np.isfinite(z).mean() > 0.5 and np.array_equal(np.isfinite(z), np.isfinite(z_f))
        assert np.max(np.abs(z[np.isfinite(z)] - z_f[np.isfinite(z)])) < 1e-5
        assert np.mean(np.all(rgb == rgb_f, -1)) > 0.999
        render_view(cid, CAM, T, s)
        builds = r.stats["builds"]
        names = {p.getJointInfo(bid, j, physicsClientId=cid)[1].decode(): j
                 for j in range(p.getNumJoints(bid, physicsClientId=cid))}
        p.resetJointState(bid, names["head_1_joint"], 0.3, physicsClientId=cid)  # out of view
        assert np.array_equal(render_view(cid, CAM, T, s)[0], rgb) and r.stats["builds"] == builds
    finally:
        w.close()


@pytest.mark.parametrize("instance_min_triangles", [0, 10 ** 9])
def test_instanced_parts_give_the_rebuilt_scenes_images(gates_with_robot, instance_min_triangles):
    """Many visible moving triangles are cast in each part's own frame (no rebuild); few are
    merged into one rebuilt scene: the images agree (depth to float rounding), and both agree
    with TinyRenderer as in test_raycast_reproduces_tinyrenderer_images."""
    w = gates_with_robot
    r = raycaster(w.client_id)
    T = look_at([0.0, 0.0, 1.5], [2.0, 0.3, 0.9])
    s = RenderSettings()
    old = r.INSTANCE_MIN_TRIANGLES
    try:
        r.INSTANCE_MIN_TRIANGLES = 10 ** 9
        r._cache.clear()
        rgb0, z0 = render_view(w.client_id, CAM, T, s)
        r.INSTANCE_MIN_TRIANGLES = instance_min_triangles
        r._cache.clear()
        r._current = None
        rgb1, z1 = render_view(w.client_id, CAM, T, s)
    finally:
        r.INSTANCE_MIN_TRIANGLES = old
        r._cache.clear()
        r._current = None
    hit0, hit1 = np.isfinite(z0), np.isfinite(z1)
    assert np.mean(hit0 != hit1) < 1e-4 and (hit0 & (z0 < 3.0)).sum() > 1000  # the robot is in view
    both = hit0 & hit1
    assert np.max(np.abs(z0[both] - z1[both])) < 1e-4
    assert np.mean(np.all(rgb0 == rgb1, -1)) > 0.999


@pytest.mark.parametrize("renderer", ["raycast", "tiny"])
def test_render_views_async_gives_the_images_of_the_moment_of_the_call(renderer):
    """The rig's three views in one call equal three render_view calls; the background render
    is not affected by the simulation moving the robot right after the call."""
    import pybullet as p

    from voxwalk.sim.camera import render_views, render_views_async

    w = build_world(SceneConfig(floor=Floor(enabled=True), robots=(StaticRobot(xy_m=(0.0, 0.0)),)))
    try:
        cid, bid = w.client_id, w.robot_ids["robot0"]
        s = RenderSettings(renderer=renderer)
        poses = [look_at([2.5, y, 1.2], [0.0, 0.0, 0.9]) for y in (0.0, -0.144, 0.07)]
        one_by_one = [render_view(cid, CAM, T, s) for T in poses]
        together = render_views(cid, CAM, poses, s)
        fut = render_views_async(cid, CAM, poses, s)
        names = {p.getJointInfo(bid, j, physicsClientId=cid)[1].decode(): j
                 for j in range(p.getNumJoints(bid, physicsClientId=cid))}
        p.resetJointState(bid, names["arm_left_1_joint"], -1.2, physicsClientId=cid)  # moves after the call
        later = fut.result()
        moved = render_view(cid, CAM, poses[0], s)[1]
        for (rgb0, z0), (rgb1, z1), (rgb2, z2) in zip(one_by_one, together, later):
            assert np.array_equal(rgb0, rgb1) and np.array_equal(z0, z1)
            assert np.array_equal(rgb0, rgb2) and np.array_equal(z0, z2)
        assert not np.array_equal(moved, one_by_one[0][1])  # the arm did move in view
    finally:
        w.close()
