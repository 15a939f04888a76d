"""Outputs committed as a set (voxwalk.formats.outdir) and interrupted runs: SIGINT/SIGTERM exit
130/143 with one line and nothing half-written, a re-run gives the uninterrupted outputs, SIGKILL
leftovers are recognised and cleaned, a second writer is refused, stereo resume checks its inputs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from voxwalk.cli import cli
from voxwalk.errors import VoxwalkError
from voxwalk.formats.outdir import check_out, leftovers, lock_path, output_lock, staged_output

from .test_bad_inputs import MAP_OPTS, STEREO_OPTS, make_dataset


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], prog_name="voxwalk")


def _one_error(r, code):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == code, (r.exit_code, r.stderr, r.exception)
    assert len(lines) == 1 and lines[0].startswith("error: interrupted by"), r.stderr
    assert "Traceback" not in r.output


def _files(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _hidden(tmp_path):
    return sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("."))


@pytest.fixture(scope="module")
def ds(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("outputs") / "ds", frames=3)


def _map_equal(a, b):
    za, zb = np.load(a / "map.npz"), np.load(b / "map.npz")
    assert sorted(za.files) == sorted(zb.files)
    for k in za.files:
        np.testing.assert_array_equal(za[k], zb[k])
    for f in ("map.npz", "map.ply"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    assert (a / "config.yaml").read_bytes() == (b / "config.yaml").read_bytes()


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_map_interrupted_leaves_nothing_and_rerun_matches(ds, tmp_path, monkeypatch, signum, code):
    ref = tmp_path / "ref"
    assert invoke("map", ds, "--out", ref, *MAP_OPTS).exit_code == 0
    from voxwalk.mapping.kernels import MapAccumulator

    calls = {"n": 0}
    orig = MapAccumulator.integrate

    def integrate(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 2:
            os.kill(os.getpid(), signum)  # a real signal, handled by the CLI
        return orig(self, *a, **kw)

    monkeypatch.setattr(MapAccumulator, "integrate", integrate)
    out = tmp_path / "out"
    r = invoke("map", ds, "--out", out, *MAP_OPTS)
    _one_error(r, code)
    assert not out.exists() and _hidden(tmp_path) == []
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the CLI's handlers are gone again
    monkeypatch.setattr(MapAccumulator, "integrate", orig)
    assert invoke("map", ds, "--out", out, *MAP_OPTS).exit_code == 0
    _map_equal(out, ref)


def test_map_replaced_only_with_overwrite_and_as_a_set(ds, tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert invoke("map", ds, "--out", out, *MAP_OPTS).exit_code == 0
    before = _files(out)
    r = invoke("map", ds, "--out", out, *MAP_OPTS)
    assert r.exit_code == 2 and "not empty; pass --overwrite" in r.stderr
    # a failure while writing the new set keeps the old one untouched
    from voxwalk.mapping import pipeline

    def boom(*a, **kw):
        raise VoxwalkError("disk full (simulated)")

    monkeypatch.setattr(pipeline, "write_map_voxel_ply", boom)
    r = invoke("map", ds, "--out", out, "--overwrite", *MAP_OPTS)
    assert r.exit_code == 2 and r.stderr.strip() == "error: disk full (simulated)"
    assert _files(out) == before and _hidden(tmp_path) == []
    monkeypatch.undo()
    (out / "stale.txt").write_text("from before")
    assert invoke("map", ds, "--out", out, "--overwrite", *MAP_OPTS).exit_code == 0
    assert not (out / "stale.txt").exists() and (out / "map.npz").is_file()


def _dead_pid():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_sigkill_leftovers_recognised_and_cleaned(ds, tmp_path):
    import socket

    out = tmp_path / "out"
    junk = tmp_path / ".out.partial-abc123"
    (junk / "sub").mkdir(parents=True)
    (junk / "sub" / "half.pfm").write_bytes(b"Pf\n")
    (tmp_path / ".out.old-xyz").mkdir()
    lock_path(out).write_text(f"{_dead_pid()} {socket.gethostname()}\n")  # its process was SIGKILLed
    r = invoke("map", ds, "--out", out, *MAP_OPTS)
    assert r.exit_code == 0, r.stderr
    assert _hidden(tmp_path) == [] and (out / "map.npz").is_file()


def test_second_writer_refused(tmp_path):
    out = tmp_path / "out"
    with output_lock(out):
        with pytest.raises(VoxwalkError, match="another voxwalk run"):
            with output_lock(out):
                pass
        assert lock_path(out).is_file()
    assert not lock_path(out).exists()


def test_staged_output_commits_only_on_success(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with staged_output(out) as tmp:
            (tmp / "a.txt").write_text("a")
            raise RuntimeError("fail")
    assert not out.exists() and leftovers(out) == [] and not lock_path(out).exists()
    with staged_output(out) as tmp:
        (tmp / "a.txt").write_text("a")
        assert not out.exists()
    assert (out / "a.txt").read_text() == "a" and _hidden(tmp_path) == []


def test_check_out_refuses_input_relations(tmp_path):
    (tmp_path / "in" / "x").mkdir(parents=True)
    for out, msg in ((tmp_path / "in", "is the input"), (tmp_path / "in" / "x", "is the input"),
                     (tmp_path, "holds the input")):
        with pytest.raises(VoxwalkError, match=msg):
            check_out(out, [tmp_path / "in"], overwrite=True)
    for out in (Path.cwd(), Path.cwd().parent, Path("/")):
        with pytest.raises(VoxwalkError, match="dedicated output folder"):
            check_out(out, [], overwrite=True)
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "in")
    with pytest.raises(VoxwalkError, match="is the input"):  # through a symlink too
        check_out(link / "o", [tmp_path / "in"])


def test_stereo_interrupted_resumes_byte_identical(ds, tmp_path, monkeypatch):
    ref = tmp_path / "ref"
    assert invoke("stereo", ds, "--out", ref, *STEREO_OPTS).exit_code == 0
    from voxwalk.stereo.pipeline import StereoMatcher

    orig = StereoMatcher.match
    calls = {"n": 0}

    def match(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return orig(self, *a, **kw)

    monkeypatch.setattr(StereoMatcher, "match", match)
    out = tmp_path / "out"
    r = invoke("stereo", ds, "--out", out, *STEREO_OPTS)
    _one_error(r, 130)
    assert (out / "disparity" / "000000.pfm").is_file() and not (out / "disparity" / "000002.pfm").exists()
    assert not lock_path(out).exists()
    monkeypatch.setattr(StereoMatcher, "match", orig)
    # a truncated file left in the output is not taken as done
    d0 = out / "disparity" / "000000.pfm"
    d0.write_bytes(d0.read_bytes()[:200])
    assert invoke("stereo", ds, "--out", out, *STEREO_OPTS).exit_code == 0
    got, want = _files(out), _files(ref)
    for sub in ("disparity", "depth", "mask", "color"):
        for name in (k for k in want if k.startswith(sub + "/")):
            assert got[name] == want[name], name
    assert got["config.yaml"] == want["config.yaml"] and got["stereo.json"] == want["stereo.json"]


def test_stereo_resume_checks_inputs(ds, tmp_path):
    import shutil

    out = tmp_path / "out"
    assert invoke("stereo", ds, "--out", out, *STEREO_OPTS).exit_code == 0
    # another dataset with the same rig and frames but other images: no frame is reused
    ds2 = tmp_path / "ds2"
    shutil.copytree(ds, ds2)
    for cam in ("left", "right"):
        p = ds2 / cam / "000001.png"
        import cv2

        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        cv2.imwrite(str(p), 255 - img)
    assert invoke("stereo", ds2, "--out", out, *STEREO_OPTS).exit_code == 0
    fresh = tmp_path / "fresh"
    assert invoke("stereo", ds2, "--out", fresh, *STEREO_OPTS).exit_code == 0
    assert (out / "disparity" / "000001.pfm").read_bytes() == (fresh / "disparity" / "000001.pfm").read_bytes()
    # another rig: the fingerprint differs, refused without --overwrite
    rig = json.loads((ds2 / "rig.json").read_text())
    rig["cameras"]["right"]["rig_from_cam"][0][3] = 0.12
    (ds2 / "rig.json").write_text(json.dumps(rig))
    r = invoke("stereo", ds2, "--out", out, *STEREO_OPTS)
    assert r.exit_code == 2 and "holds results made from other inputs" in r.stderr
    assert invoke("stereo", ds2, "--out", out, "--overwrite", *STEREO_OPTS).exit_code == 0


def test_stereo_failure_before_any_frame_leaves_nothing(ds, tmp_path, monkeypatch):
    from voxwalk.stereo.pipeline import StereoMatcher

    def match(self, *a, **kw):
        raise VoxwalkError("matcher failed (simulated)")

    monkeypatch.setattr(StereoMatcher, "match", match)
    out = tmp_path / "out"
    r = invoke("stereo", ds, "--out", out, *STEREO_OPTS)
    assert r.exit_code == 2 and r.stderr.strip() == "error: matcher failed (simulated)"
    assert not out.exists() and _hidden(tmp_path) == []


def test_written_json_is_strict(tmp_path):
    from voxwalk.formats.atomic import atomic_write_json, read_json

    p = atomic_write_json(tmp_path / "r.json", {"a": float("nan"), "b": [1.0, float("inf")], "c": np.float32(2)})
    assert json.loads(p.read_text(), parse_constant=lambda c: pytest.fail(c)) == {"a": None, "b": [1.0, None], "c": 2.0}
    assert read_json(p) == {"a": None, "b": [1.0, None], "c": 2.0}


def test_os_error_is_one_line_and_leaves_nothing(ds, tmp_path, monkeypatch):
    from voxwalk.mapping import pipeline

    def full(*a, **kw):
        raise OSError(28, "No space left on device", str(tmp_path / "x" / "map.ply"))

    monkeypatch.setattr(pipeline, "write_map_voxel_ply", full)
    out = tmp_path / "out"
    r = invoke("map", ds, "--out", out, *MAP_OPTS)
    assert r.exit_code == 2 and r.stderr.strip() == f"error: {tmp_path / 'x' / 'map.ply'}: No space left on device"
    assert not out.exists() and _hidden(tmp_path) == []


def test_two_dataset_writers_on_one_folder(tmp_path):
    from voxwalk.formats.dataset import DatasetWriter

    out = tmp_path / "cap"
    with DatasetWriter(out, {"cameras": {}}):
        with pytest.raises(VoxwalkError, match="another voxwalk run"):
            DatasetWriter(out, {"cameras": {}})
    assert not out.exists() and _hidden(tmp_path) == []


def test_capture_sigterm_removes_dataset_and_texture_folders(tmp_path, monkeypatch):
    import tempfile

    import yaml

    from voxwalk.sim import camera

    systmp = tmp_path / "systmp"
    systmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(systmp))  # where build_world puts voxwalk-tex-*
    scene = {"name": "tiny", "floor": {"size_m": [4.0, 4.0]},
             "boxes": [{"center_m": [2.0, 0.0, 0.25], "size_m": [0.5, 0.5, 0.5]}],
             "trajectory": {"kind": "straight", "start_xy_m": [0.0, 0.0], "end_xy_m": [0.2, 0.0], "frames": 2}}
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene))
    orig, calls = camera.render_view, {"n": 0}

    def render_view(*a, **kw):
        calls["n"] += 1
        assert any(systmp.glob("voxwalk-tex-*"))
        if calls["n"] == 4:  # second frame
            os.kill(os.getpid(), signal.SIGTERM)
        return orig(*a, **kw)

    monkeypatch.setattr(camera, "render_view", render_view)
    out = tmp_path / "cap"
    r = invoke("capture", "--scene", tmp_path / "scene.yaml", "--out", out, "--quiet")
    _one_error(r, 143)
    assert calls["n"] >= 4
    assert not out.exists() and _hidden(tmp_path) == [] and list(systmp.iterdir()) == []


_SLOW_CHILD = """
import importlib, sys, time
from voxwalk.cli import main
obj = importlib.import_module(sys.argv[1])
*owners, name = sys.argv[2].split(".")
for o in owners:
    obj = getattr(obj, o)
orig, sleep_s = getattr(obj, name), float(sys.argv[3])
def slow(*a, **kw):
    time.sleep(sleep_s)
    return orig(*a, **kw)
setattr(obj, name, slow)
sys.argv = ["voxwalk"] + sys.argv[4:]
main()
"""


def _start_slow(args, module, target, sleep_s):
    """``voxwalk ARGS`` in a child process whose ``module.target`` sleeps first (so that it can be
    killed at a known stage)."""
    return subprocess.Popen([sys.executable, "-c", _SLOW_CHILD, module, target, str(sleep_s), *map(str, args)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _wait_for(cond, proc, timeout_s=120.0):
    import time

    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, "the child ended before it could be killed"
        assert time.monotonic() - t0 < timeout_s, "timed out waiting for the child"
        time.sleep(0.05)


def test_sigkill_of_map_while_writing_then_rerun(ds, tmp_path):
    ref = tmp_path / "ref"
    assert invoke("map", ds, "--out", ref, *MAP_OPTS).exit_code == 0
    out = tmp_path / "out"
    proc = _start_slow(["map", ds, "--out", out, *MAP_OPTS], "voxwalk.mapping.pipeline", "write_map_voxel_ply", 30)
    try:
        _wait_for(lambda: any(tmp_path.glob(".out.partial-*/map.npz")), proc)
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not out.exists() and lock_path(out).is_file() and leftovers(out)  # what a SIGKILL leaves
    r = invoke("map", ds, "--out", out, *MAP_OPTS)
    assert r.exit_code == 0, r.stderr
    assert _hidden(tmp_path) == []
    _map_equal(out, ref)


def test_sigkill_of_stereo_then_resume(ds, tmp_path):
    ref = tmp_path / "ref"
    assert invoke("stereo", ds, "--out", ref, *STEREO_OPTS).exit_code == 0
    out = tmp_path / "out"
    proc = _start_slow(["stereo", ds, "--out", out, *STEREO_OPTS], "voxwalk.stereo.pipeline",
                       "StereoMatcher.match", 1.0)
    try:
        _wait_for(lambda: (out / "color" / "000000.png").is_file(), proc)
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert lock_path(out).is_file() and not (out / "disparity" / "000002.pfm").exists()
    r = invoke("stereo", ds, "--out", out, *STEREO_OPTS)
    assert r.exit_code == 0, r.stderr
    assert not lock_path(out).exists()
    got, want = _files(out), _files(ref)
    for sub in ("disparity", "depth", "mask", "color"):
        for name in (k for k in want if k.startswith(sub + "/")):
            assert got[name] == want[name], name
