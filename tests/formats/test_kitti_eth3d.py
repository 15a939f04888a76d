"""KITTI and ETH3D readers on tiny generated folders: layout detection, 16-bit disparity PNGs,
calibration files, non-occlusion masks."""

import cv2
import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.formats import eth3d, kitti
from voxwalk.formats import middlebury as mb

P2 = [721.5, 0, 609.6, 44.86, 0, 721.5, 172.9, 0.2164, 0, 0, 1, 0.002746]
P3 = [721.5, 0, 609.6, -339.5, 0, 721.5, 172.9, 2.2e-3, 0, 0, 1, 2.7e-3]


def _png(path, img):
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), img)


def test_kitti_2015_layout_and_calib(tmp_path):
    t = tmp_path / "kitti" / "training"
    img = np.zeros((8, 12), np.uint8)
    for n in ("000000_10", "000000_11", "000001_10"):
        _png(t / "image_2" / f"{n}.png", img)
    for n in ("000000_10", "000001_10"):
        _png(t / "image_3" / f"{n}.png", img)
    _png(t / "disp_occ_0" / "000000_10.png", np.full((8, 12), 2560, np.uint16))
    (t / "calib_cam_to_cam").mkdir()
    (t / "calib_cam_to_cam" / "000000.txt").write_text(
        "calib_time: 09-Jan-2012 13:57:47\nP_rect_02: " + " ".join(map(str, P2)) + "\nP_rect_03: "
        + " ".join(map(str, P3)) + "\n")
    for root in (tmp_path / "kitti", t):  # the benchmark folder or its training/ folder
        assert kitti.is_kitti(root)
        lay = kitti.read_layout(root)
        assert (lay.left_dir, lay.right_dir) == ("image_2", "image_3")
        assert [f.name for f in lay.frames] == ["000000_10", "000001_10"]  # _11 is the next frame (flow), not a pair
        assert lay.frames[0].gt_all is not None and lay.frames[1].gt_all is None and lay.frames[0].gt_noc is None
        assert lay.frames[0].calib is not None and lay.frames[1].calib is None
    f, b = kitti.read_calib(lay.frames[0].calib, "image_2")
    assert f == 721.5 and b == pytest.approx((44.86 + 339.5) / 721.5)
    d = kitti.read_disparity_png(lay.frames[0].gt_all)
    assert d.dtype == np.float32 and np.all(d == 10.0)
    assert not kitti.is_kitti(tmp_path / "kitti" / "training" / "image_2")


def test_kitti_2012_layout_and_calib(tmp_path):
    t = tmp_path / "training"
    img = np.zeros((8, 12, 3), np.uint8)
    _png(t / "colored_0" / "000003_10.png", img)
    _png(t / "colored_1" / "000003_10.png", img)
    _png(t / "disp_noc" / "000003_10.png", np.zeros((8, 12), np.uint16))
    _png(t / "disp_occ" / "000003_10.png", np.zeros((8, 12), np.uint16))
    (t / "calib").mkdir()
    (t / "calib" / "000003.txt").write_text("".join(f"P{i}: " + " ".join(map(str, P2 if i % 2 == 0 else P3)) + "\n"
                                                    for i in range(4)))
    lay = kitti.read_layout(tmp_path)
    assert lay.left_dir == "colored_0" and [f.name for f in lay.frames] == ["000003_10"]
    fr = lay.frames[0]
    assert fr.gt_all.parent.name == "disp_occ" and fr.gt_noc.parent.name == "disp_noc"
    f, b = kitti.read_calib(fr.calib, "colored_0")
    assert b == pytest.approx(384.36 / 721.5)
    assert np.all(np.isinf(kitti.read_disparity_png(fr.gt_all)))  # 0 = no ground truth


def test_kitti_disparity_png_roundtrip_and_bad_files(tmp_path):
    d = np.array([[0.0, 1.5, np.inf], [255.99, 300.0, 0.004]], np.float32)
    png = kitti.disparity_png(d)
    np.testing.assert_array_equal(png, [[0, 384, 0], [65533, 65535, 1]])
    _png(tmp_path / "d.png", png)
    back = kitti.read_disparity_png(tmp_path / "d.png")
    np.testing.assert_allclose(back[np.isfinite(back)], png[png > 0] / 256.0)
    _png(tmp_path / "u8.png", np.zeros((4, 4), np.uint8))
    with pytest.raises(VoxwalkError, match="expected a 16-bit single-channel PNG"):
        kitti.read_disparity_png(tmp_path / "u8.png")
    (tmp_path / "c.txt").write_text("P_rect_02: 1 2 3\n")
    with pytest.raises(VoxwalkError, match="c.txt: expected P_rect_02 and P_rect_03"):
        kitti.read_calib(tmp_path / "c.txt", "image_2")
    (tmp_path / "c.txt").write_text("P_rect_02: " + " ".join(map(str, P3)) + "\nP_rect_03: " + " ".join(map(str, P2)))
    with pytest.raises(VoxwalkError, match="right camera to the right"):
        kitti.read_calib(tmp_path / "c.txt", "image_2")
    with pytest.raises(VoxwalkError, match="expected a KITTI stereo folder"):
        kitti.read_layout(tmp_path)


def _scene(root, grey=True, mask=True):
    H, W = 6, 10
    img = np.zeros((H, W), np.uint8) if grey else np.zeros((H, W, 3), np.uint8)
    _png(root / "im0.png", img)
    _png(root / "im1.png", img)
    K = np.array([[500.0, 0, 5], [0, 500.0, 3], [0, 0, 1]])
    mb.write_calib(root / "calib.txt", mb.MiddleburyCalib(K, K, 0.0, 60.0, W, H, 16))
    if mask:
        m = np.full((H, W), 255, np.uint8)
        m[:, :3] = 128
        _png(root / eth3d.MASK, m)
    return root


def test_eth3d_scene_detection_and_mask(tmp_path):
    a = _scene(tmp_path / "delivery_area_1l")
    assert eth3d.is_scene(a) and mb.is_scene(a)
    m = eth3d.read_nocc_mask(a, (6, 10))
    assert m.shape == (6, 10) and m[:, 3:].all() and not m[:, :3].any()
    with pytest.raises(VoxwalkError, match="expected the size of im0.png"):
        eth3d.read_nocc_mask(a, (5, 10))
    b = _scene(tmp_path / "grey_no_mask", mask=False)   # ETH3D test scenes: grey images, no mask
    assert eth3d.is_scene(b) and eth3d.read_nocc_mask(b) is None
    c = _scene(tmp_path / "Motorcycle", grey=False, mask=False)  # Middlebury: colour images
    assert mb.is_scene(c) and not eth3d.is_scene(c)
    files = eth3d.write_submission(tmp_path / "out", "delivery_area_1l", np.ones((6, 10), np.float32), 0.25)
    assert [f.name for f in files] == ["delivery_area_1l.pfm", "delivery_area_1l.txt"]
    assert files[0].parent.name == "low_res_two_view" and files[1].read_text() == "runtime 0.2500\n"
