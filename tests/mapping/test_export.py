"""map.ply (Open3D voxel grid), map_points.ply and map.bt (OctoMap) read back by Open3D and
octomap-python, cell by cell; .bt maps made elsewhere as voxwalk GridMaps."""

import json
import subprocess
import sys

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.mapping.export import (CLASS_COLORS, read_ply, read_voxel_ply, write_map_points_ply,
                                    write_map_voxel_ply)
from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.mapping.octomap_io import bt_offset_m, load_map, read_bt, write_bt


def _random_map(origin=(2.5, -1.0, -0.5), shape=(9, 7, 5), res=0.02, seed=0):
    rng = np.random.default_rng(seed)
    spec = GridSpec(origin, res, shape)
    labels = rng.choice([Label.OUT_OF_VIEW, Label.UNKNOWN, Label.HIDDEN, Label.OBSERVED], size=shape,
                        p=[0.2, 0.1, 0.1, 0.6]).astype(np.uint8)
    obs = labels == Label.OBSERVED
    co = np.where(obs, rng.integers(0, 5, shape), 0).astype(np.uint16)
    cv = np.where(obs, rng.integers(0, 5, shape), 0).astype(np.uint16)
    cv[obs & (co + cv == 0)] = 1
    return GridMap(spec, labels, co, cv, p_thd=0.5)


_O3D = """
import json, sys, numpy as np, open3d as o3d
vg = o3d.io.read_voxel_grid(sys.argv[1])
vs = vg.get_voxels()
idx = np.array([v.grid_index for v in vs]).reshape(-1, 3)
col = np.array([v.color for v in vs]).reshape(-1, 3)
ctr = np.array([vg.get_voxel_center_coordinate(v.grid_index) for v in vs]).reshape(-1, 3)
pc = o3d.io.read_point_cloud(sys.argv[2])
print(json.dumps({"origin": np.asarray(vg.origin).tolist(), "voxel_size": vg.voxel_size, "index": idx.tolist(),
                  "color": col.tolist(), "centre": ctr.tolist(), "points": np.asarray(pc.points).tolist()}))
"""


def _open3d_read(vox_ply, points_ply):
    """Open3D in a child process with a timeout, as the other Open3D tests do."""
    p = subprocess.run([sys.executable, "-c", _O3D, str(vox_ply), str(points_ply)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_open3d_reads_map_ply_as_the_occupied_voxels(tmp_path):
    gm = _random_map()
    n_vox = write_map_voxel_ply(gm, tmp_path / "map.ply", ("OCCUPIED", "HIDDEN"))
    n_pts = write_map_points_ply(gm, tmp_path / "map_points.ply", ("OCCUPIED",))
    occ, hid = gm.occupied(), gm.labels == Label.HIDDEN
    assert n_vox == occ.sum() + hid.sum() and n_pts == occ.sum() > 0
    got = _open3d_read(tmp_path / "map.ply", tmp_path / "map_points.ply")
    assert got["voxel_size"] == pytest.approx(0.02, abs=1e-12)
    np.testing.assert_allclose(got["origin"], np.array(gm.spec.origin_m) - 0.01, atol=1e-12)  # corner of voxel 0
    idx = np.array(got["index"])
    mask = np.zeros(gm.spec.shape, bool)
    mask[tuple(idx.T)] = True
    np.testing.assert_array_equal(mask, occ | hid)  # cell by cell, each voxel once
    assert len(idx) == n_vox
    col = np.rint(np.array(got["color"]) * 255).astype(int)
    want = np.where(occ[tuple(idx.T)][:, None], CLASS_COLORS["OCCUPIED"], CLASS_COLORS["HIDDEN"])
    np.testing.assert_array_equal(col, want)
    # Open3D's voxel centres are map.npz's metric centres
    np.testing.assert_allclose(got["centre"], np.asarray(gm.spec.origin_m) + 0.02 * idx, atol=1e-9)
    # map_points.ply: the occupied voxel centres in metres
    pts = np.array(got["points"])
    np.testing.assert_allclose(np.sort(pts, 0), np.sort(np.asarray(gm.spec.origin_m) + 0.02 * np.argwhere(occ), 0),
                               atol=1e-5)
    # voxwalk's own readers
    origin, size, rec = read_voxel_ply(tmp_path / "map.ply")
    assert size == 0.02 and len(rec) == n_vox and set(np.unique(rec["label"])) == {Label.OCCUPIED, Label.HIDDEN}
    np.testing.assert_allclose(rec["p"][rec["label"] == Label.OCCUPIED], gm.probability()[occ], rtol=1e-6)
    assert len(read_ply(tmp_path / "map_points.ply")) == n_pts


def _octomap_labels(path, points):
    import octomap

    tree = octomap.OcTree(1.0)
    assert tree.readBinary(str(path).encode())
    return tree.getResolution(), np.asarray(tree.getLabels(np.asarray(points, np.float64)))


@pytest.mark.parametrize("origin", [(2.5, -1.0, -0.5), (0.01, -0.99, 0.03), (0.107, 0.0, -0.211)])
def test_octomap_reads_map_bt_cell_by_cell(tmp_path, origin):
    gm = _random_map(origin=origin, seed=1)
    info = write_bt(gm, tmp_path / "map.bt")
    occ, free = gm.occupied(), gm.free()
    assert info["occupied"] == occ.sum() > 0 and info["free"] == free.sum() > 0
    off = np.array(info["offset_m"])
    assert np.all(np.abs(off) <= 0.01 + 1e-12)
    if origin == (0.01, -0.99, 0.03):  # centres already on OctoMap's cell centres: no shift
        np.testing.assert_allclose(off, 0.0, atol=1e-12)
    if origin == (2.5, -1.0, -0.5):  # centres on multiples of the resolution: half a voxel
        np.testing.assert_allclose(off, 0.01, atol=1e-12)
    centres = gm.spec.centers().reshape(-1, 3) + off
    res, lab = _octomap_labels(tmp_path / "map.bt", centres)
    assert res == pytest.approx(0.02)
    want = np.where(occ, 1, np.where(free, 0, -1)).reshape(-1)
    np.testing.assert_array_equal(lab, want)
    # one voxel further out on every side is unknown to OctoMap
    lo = np.asarray(gm.spec.origin_m) + off - 0.02
    _, lab_out = _octomap_labels(tmp_path / "map.bt", lo[None])
    assert lab_out[0] == -1
    # and voxwalk reads it back: the same cells, shifted by the offset
    back = read_bt(tmp_path / "map.bt")
    assert back.spec.resolution_m == pytest.approx(0.02)
    k0 = np.rint((np.asarray(back.spec.origin_m) - np.asarray(gm.spec.origin_m) - off) / 0.02).astype(int)
    assert np.all(k0 >= 0)  # the tree's known box lies inside the original grid
    ob = np.zeros(gm.spec.shape, bool)
    fb = np.zeros(gm.spec.shape, bool)
    sl = tuple(slice(k, k + n) for k, n in zip(k0, back.spec.shape))
    ob[sl], fb[sl] = back.occupied(), back.free()
    np.testing.assert_array_equal(ob, occ)
    np.testing.assert_array_equal(fb, free)


def test_read_bt_made_by_octomap(tmp_path):
    """A tree built with OctoMap's own ray insertion (pruned free space included) read as a GridMap."""
    import octomap

    tree = octomap.OcTree(0.05)
    ys, zs = np.meshgrid(np.arange(-0.5, 0.5, 0.02), np.arange(0.0, 1.0, 0.02), indexing="ij")
    wall = np.stack([np.full(ys.size, 2.0), ys.ravel(), zs.ravel()], 1)
    tree.insertPointCloud(wall, np.array([0.0, 0.0, 0.5]))
    tree.updateInnerOccupancy()
    tree.writeBinary(str(tmp_path / "wall.bt").encode())
    gm = read_bt(tmp_path / "wall.bt", observations=3)
    assert gm.spec.resolution_m == pytest.approx(0.05)
    centres = gm.spec.centers().reshape(-1, 3)
    _, lab = _octomap_labels(tmp_path / "wall.bt", centres)
    lab = lab.reshape(gm.spec.shape)
    np.testing.assert_array_equal(gm.occupied(), lab == 1)
    np.testing.assert_array_equal(gm.free(), lab == 0)
    np.testing.assert_array_equal(gm.labels == Label.OUT_OF_VIEW, lab == -1)
    assert (lab == 0).sum() > (lab == 1).sum() > 0
    obs = gm.labels == Label.OBSERVED
    np.testing.assert_array_equal((gm.cnt_occupied + gm.cnt_vacant)[obs], 3)
    # the wall is at x = 2.0 m (cell 40 spans 2.00..2.05 m)
    xs = gm.spec.axis_centers(0)[np.unique(np.argwhere(gm.occupied())[:, 0])]
    np.testing.assert_allclose(xs, [2.025], atol=1e-9)
    assert isinstance(load_map(tmp_path / "wall.bt"), GridMap)


def test_read_bt_bad_inputs(tmp_path):
    with pytest.raises(VoxwalkError, match="no such OctoMap file"):
        read_bt(tmp_path / "nothing.bt")
    (tmp_path / "x.bt").write_bytes(b"not an octree")
    with pytest.raises(VoxwalkError, match="not an OctoMap binary tree"):
        read_bt(tmp_path / "x.bt")
    gm = _random_map()
    write_bt(gm, tmp_path / "m.bt")
    with pytest.raises(VoxwalkError, match="over max_memory_mb"):
        read_bt(tmp_path / "m.bt", max_memory_mb=1e-6)


def test_bt_offset():
    assert np.allclose(bt_offset_m(GridSpec((0.0, 0.01, -0.03), 0.02, (1, 1, 1))), [0.01, 0.0, 0.0])


def test_plan_accepts_a_bt_map(tmp_path):
    """`voxwalk plan MAP.bt` plans the same steps as on the map.npz the .bt was written from."""
    from click.testing import CliRunner

    from voxwalk.cli import cli
    from voxwalk.planning.synthetic import scene_map
    from voxwalk.scene import load_scene

    spec = GridSpec.from_bounds((0.01, -0.99, 0.01), (6.01, 0.99, 2.09), 0.02)  # on OctoMap's cell centres
    gm = scene_map(load_scene("gates"), spec)
    gm.save(tmp_path / "map.npz")
    assert write_bt(gm, tmp_path / "map.bt")["offset_m"] == [0.0, 0.0, 0.0]
    out = {}
    for name in ("map.npz", "map.bt"):
        r = CliRunner().invoke(cli, ["plan", str(tmp_path / name), "--robot", "talos", "--scene", "gates",
                                     "--out", str(tmp_path / name.replace(".", "_"))])
        assert r.exit_code == 0, r.output
        out[name] = json.loads((tmp_path / name.replace(".", "_") / "plan.json").read_text())
    a, b = out["map.npz"], out["map.bt"]
    assert len(a["steps"]) == len(b["steps"]) > 10
    for sa, sb in zip(a["steps"], b["steps"]):
        assert sa["waist_height_m"] == pytest.approx(sb["waist_height_m"], abs=1e-9)
        assert sa["robot_width_m"] == pytest.approx(sb["robot_width_m"], abs=1e-9)
    r = CliRunner().invoke(cli, ["plan", str(tmp_path / "bad.bt"), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "no such OctoMap file" in r.output


def test_cover_xy_grows_a_map_with_never_observed_cells():
    from voxwalk.mapping.octomap_io import cover_xy

    gm = _random_map(origin=(0.17, -0.99, 0.03), shape=(6, 5, 4))
    assert cover_xy(gm, (0.2, -0.95)) is gm  # already inside
    big = cover_xy(gm, (0.0, 0.0))
    xs, ys = big.spec.axis_centers(0), big.spec.axis_centers(1)
    assert xs[0] <= 0.0 <= xs[-1] and ys[0] <= 0.0 <= ys[-1]  # the start lies inside the grid's cells
    k = np.rint((np.array(gm.spec.origin_m) - np.array(big.spec.origin_m)) / 0.02).astype(int)
    sl = tuple(slice(a, a + n) for a, n in zip(k, gm.spec.shape))
    np.testing.assert_array_equal(big.labels[sl], gm.labels)
    np.testing.assert_array_equal(big.cnt_occupied[sl], gm.cnt_occupied)
    outside = np.ones(big.spec.shape, bool)
    outside[sl] = False
    assert np.all(big.labels[outside] == Label.OUT_OF_VIEW) and not big.cnt_vacant[outside].any()
