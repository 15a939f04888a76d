"""Robot config -> Pinocchio model and the PyBullet URDF (mesh paths, mirrored meshes)."""

import re

import numpy as np
import pytest

from voxwalk.robot.config import load_robot
from voxwalk.robot.model import load_model, pybullet_urdf, read_stl


def test_model_loads_with_roles_and_stands_on_the_floor():
    cfg = load_robot("talos")
    m = load_model(cfg)
    assert m.model.nq == 39 and abs(m.mass_kg - 90.27) < 0.1
    q = m.standard_q()
    for foot in (cfg.left_sole_frame, cfg.right_sole_frame):
        assert abs(m.frame_pose(q, foot)[2, 3]) < 1e-9
    rig = m.world_from_rig(q)
    assert 1.5 < rig[2, 3] < 1.7  # the head cameras at Talos's head height


def test_pybullet_urdf_has_absolute_meshes_and_no_mirroring_scale():
    text = pybullet_urdf(load_robot("talos")).read_text()
    assert "package://" not in text
    assert not re.findall(r'scale="[^"]*-', text)
    mirrored = re.findall(r'filename="([^"]*voxwalk[^"]*meshes[^"]*\.stl)"', text)
    assert mirrored  # Talos's right limbs come mirrored in the URDF
    tris = read_stl(__import__("pathlib").Path(mirrored[0]))
    assert tris.ndim == 3 and tris.shape[1:] == (3, 3) and len(tris) > 10


@pytest.mark.parametrize("renderer", ["raycast", "tiny"])
def test_rendered_robot_depth_is_left_right_symmetric(renderer):
    """Talos in its standard posture is mirror-symmetric; PyBullet drew the inner faces of its
    mirrored right-limb meshes (depth up to 13 cm too far) until the meshes were pre-mirrored."""
    from voxwalk.geometry import look_at
    from voxwalk.robot.config import CameraSpec
    from voxwalk.scene import Floor, SceneConfig, StaticRobot
    from voxwalk.sim.camera import RenderSettings, render_view
    from voxwalk.sim.world import build_world

    w = build_world(SceneConfig(floor=Floor(enabled=False), robots=(StaticRobot(xy_m=(0.0, 0.0)),)))
    try:
        cam = CameraSpec(width_px=617, height_px=472, vfov_deg=50.0)  # odd width: centre column on y = 0
        _, z = render_view(w.client_id, cam, look_at([3.0, 0.0, 0.9], [0.0, 0.0, 0.9]),
                           RenderSettings(renderer=renderer))
    finally:
        w.close()
    m = np.isfinite(z) & np.isfinite(z[:, ::-1])
    diff = np.abs(z[m] - z[:, ::-1][m])
    assert m.sum() > 10_000
    assert np.median(diff) < 0.003 and np.percentile(diff, 95) < 0.05  # was 7 mm and 132 mm
