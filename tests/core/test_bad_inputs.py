"""The bad-input battery: every command refuses bad input with one ``error:`` line, exit 2, no
traceback and nothing left behind (README, "bad input"). One parametrised table per command, run
in-process through click's CliRunner on small seeded synthetic inputs.

Each case is ``(id, setup, expect)``: ``setup(env)`` makes the bad input in ``env.tmp`` and
returns the command line (with ``{out}`` for the output path); ``expect`` is a text the error line
must contain (the input it names).
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from voxwalk.cli import cli
from voxwalk.formats.dataset import DatasetWriter
from voxwalk.formats.pfm import write_pfm
from voxwalk.mapping.grid import GridMap, GridSpec

H, W, F_PX, B_M = 24, 32, 40.0, 0.1


# --- inputs ---------------------------------------------------------------------------------

def _cam(x, y):
    T = np.eye(4)
    T[:3, 3] = [x, y, 0]
    return {"K": [[F_PX, 0, (W - 1) / 2], [0, F_PX, (H - 1) / 2], [0, 0, 1]], "width_px": W, "height_px": H,
            "distortion": [0.0] * 5, "rig_from_cam": T.tolist()}


def make_dataset(root: Path, frames: int = 2) -> Path:
    rng = np.random.default_rng(0)
    rig = {"reference": "left", "cameras": {"left": _cam(0, 0), "right": _cam(B_M, 0), "top": _cam(0, -0.05)}}
    # the camera looks along world +x from 1 m up (OpenCV axes: x right, y down, z forward)
    T = np.array([[0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 1.0], [0, 0, 0, 1]], float)
    with DatasetWriter(root, rig) as wr:
        for _ in range(frames):
            img = rng.integers(0, 255, (H, W), dtype=np.uint8)
            wr.add_frame({"left": img, "right": np.roll(img, -4, axis=1), "top": img},
                         np.full((H, W), 2.0, np.float32), np.eye(4), {"left": T, "right": T, "top": T})
        wr.commit()
    return root


def make_map(path: Path) -> Path:
    spec = GridSpec((0.0, -0.2, 0.0), 0.1, (6, 5, 20))
    gm = GridMap.empty(spec, 0.8)
    gm.labels[:] = 5
    gm.cnt_vacant[:] = 3
    gm.save(path)
    return path


def plan_dict() -> dict:
    steps = []
    for k in range(3):
        steps.append({"index": k, "swing_foot": "left" if k % 2 == 0 else "right",
                      "foot": {"x_m": 0.2 * (k + 1), "y_m": 0.1 if k % 2 == 0 else -0.1, "yaw_rad": 0.0},
                      "single_support_s": 0.8, "double_support_s": 0.2, "waist_height_m": 1.0,
                      "torso_yaw_rad": 0.0, "torso_pitch_rad": 0.0, "arms": "standard", "neck_pitch_rad": 0.1,
                      "step_length_m": 0.2})
    return {"format": "voxwalk-plan", "version": 1, "robot": "talos", "start": {"x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0},
            "initial_waist_height_m": 1.0, "steps": steps, "stop": None}


def spec_dict() -> dict:
    return {"format": "voxwalk-walk-spec", "robot": "talos", "step_length_m": 0.2, "single_support_s": 0.8,
            "double_support_s": 0.2, "first_foot": "left", "segments": [{"distance_m": 0.6}]}


def scene_dict() -> dict:
    return {"name": "bad", "start_xy_m": [0.0, 0.0], "start_yaw_rad": 0.0,
            "floor": {"size_m": [10.0, 6.0], "texel_m": 0.02},
            "gates": [{"name": "g", "distance_m": 3.0, "width_m": 2.0, "height_m": 2.0, "thickness_m": 0.05,
                       "opening": {"width_m": 1.0, "height_m": 1.5, "bottom_m": 0.0, "lateral_m": 0.0}}],
            "boxes": [{"name": "b", "center_m": [2.0, 1.0, 0.25], "size_m": [0.5, 0.5, 0.5], "yaw_rad": 0.0}],
            "trajectory": {"kind": "straight", "start_xy_m": [0.0, 0.0], "end_xy_m": [1.0, 0.0], "frames": 2}}


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("bad_inputs_base")
    ds = make_dataset(root / "ds")
    st = root / "stereo"  # a `voxwalk stereo`-like output: depth/ only
    (st / "depth").mkdir(parents=True)
    for i in range(2):
        write_pfm(st / "depth" / f"{i:06d}.pfm", np.full((H, W), 2.0, np.float32))
    return {"ds": ds, "stereo": st, "map": make_map(root / "map.npz")}


@dataclass
class Env:
    tmp: Path
    base: dict

    def copy_ds(self, name: str = "ds") -> Path:
        dst = self.tmp / name
        if not dst.exists():
            shutil.copytree(self.base["ds"], dst)
        return dst

    def json(self, rel: str, fn, name: str = "ds") -> Path:
        """Copy the dataset and apply ``fn`` to the JSON file ``rel`` (fn may return a new value)."""
        ds = self.copy_ds(name)
        p = ds / rel
        d = json.loads(p.read_text())
        r = fn(d)
        p.write_text(json.dumps(d if r is None else r))
        return ds

    def write(self, name: str, text: str | bytes) -> Path:
        p = self.tmp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        (p.write_bytes if isinstance(text, bytes) else p.write_text)(text)
        return p

    def yaml(self, name: str, d) -> Path:
        return self.write(name, yaml.safe_dump(d, sort_keys=False))

    def plan(self, fn=None, name: str = "plan.json", raw: str | None = None) -> Path:
        d = plan_dict()
        if fn is not None:
            r = fn(d)
            d = d if r is None else r
        # "__INF__" becomes 1e999: valid JSON that Python parses as inf (the reader must refuse it)
        return self.write(name, raw if raw is not None else json.dumps(d).replace('"__INF__"', "1e999"))

    def spec(self, fn=None, name: str = "spec.yaml") -> Path:
        d = spec_dict()
        if fn is not None:
            r = fn(d)
            d = d if r is None else r
        return self.yaml(name, d)

    def scene(self, fn=None, name: str = "scene.yaml") -> Path:
        d = scene_dict()
        if fn is not None:
            r = fn(d)
            d = d if r is None else r
        return self.yaml(name, d)


def _listing(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.stat().st_size for p in sorted(folder.rglob("*"))} if folder.exists() else {}


def run_bad(env: Env, args: list, expect: str, out: Path):
    before = _listing(env.tmp)
    r = CliRunner().invoke(cli, [str(a).replace("{out}", str(out)) for a in args], prog_name="voxwalk")
    err = r.stderr
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert r.exit_code == 2, f"exit {r.exit_code}; stderr: {err!r}; stdout: {r.stdout!r}; exc: {r.exception!r}"
    assert len(lines) == 1 and lines[0].startswith("error: "), f"expected one error: line, got {err!r}"
    assert expect in lines[0], f"{expect!r} not in {lines[0]!r}"
    assert "Traceback" not in r.output
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    after = _listing(env.tmp)
    # nothing left behind: no new files anywhere in the case's folder (no partial output, no
    # hidden temporary folders or locks), and what was there is unchanged
    assert after == before, f"left behind: {sorted(set(after) ^ set(before))}"
    return lines[0]


def _set(path: str, value):
    """A mutation setting ``a.b[0].c`` of a dict to ``value``."""
    def fn(d):
        keys = []
        for part in path.split("."):
            while "[" in part:
                name, rest = part.split("[", 1)
                if name:
                    keys.append(name)
                idx, part = rest.split("]", 1)
                keys.append(int(idx))
            if part:
                keys.append(part)
        cur = d
        for k in keys[:-1]:
            cur = cur[k]
        if value is _DELETE:
            del cur[keys[-1]]
        else:
            cur[keys[-1]] = value
    return fn


_DELETE = object()
NAN, INF = float("nan"), float("inf")


# --- the tables -------------------------------------------------------------------------------
# setup(env) -> args; "{out}" is the case's output path (env.tmp / "out")

def _ds(e, rel, path, value):
    return e.json(rel, _set(path, value))


DATASET_FAULTS = [  # (id, make the bad dataset, text the error names)
    ("dataset-binary", lambda e: (e.copy_ds() / "dataset.json").write_bytes(b"\xff\xfe\x00bin") and e.copy_ds(),
     "dataset.json: not valid JSON"),
    ("dataset-list", lambda e: e.json("dataset.json", lambda d: [d]), "dataset.json: expected a JSON object"),
    ("dataset-nan-literal", lambda e: (e.copy_ds() / "dataset.json").write_text('{"format": NaN}') and e.copy_ds(),
     "dataset.json: not valid JSON"),
    ("dataset-format", lambda e: _ds(e, "dataset.json", "format", "other"), "dataset.json: format"),
    ("dataset-version", lambda e: _ds(e, "dataset.json", "version", 7), "dataset.json: version"),
    ("dataset-num-frames-str", lambda e: _ds(e, "dataset.json", "num_frames", "2"), "num_frames"),
    ("dataset-num-frames-0", lambda e: _ds(e, "dataset.json", "num_frames", 0), "num_frames"),
    ("dataset-num-frames-huge", lambda e: _ds(e, "dataset.json", "num_frames", 10**9), "num_frames"),
    ("dataset-num-frames-mismatch", lambda e: _ds(e, "dataset.json", "num_frames", 3), "frames.json: expected a list of 3"),
    ("dataset-cameras-no-left", lambda e: _ds(e, "dataset.json", "cameras", ["right", "top"]), "cameras"),
    ("dataset-cameras-path", lambda e: _ds(e, "dataset.json", "cameras", ["left", "right", "../x"]), "cameras"),
    ("dataset-cameras-dup", lambda e: _ds(e, "dataset.json", "cameras", ["left", "right", "left"]), "cameras"),
    ("rig-missing", lambda e: (e.copy_ds() / "rig.json").unlink() or e.copy_ds(), "rig.json: no such dataset file"),
    ("rig-no-cameras", lambda e: e.json("rig.json", lambda d: {"reference": "left"}), "rig.json: expected an object"),
    ("rig-no-top", lambda e: _ds(e, "rig.json", "cameras.top", _DELETE), "cameras.top: missing"),
    ("rig-K-shape", lambda e: _ds(e, "rig.json", "cameras.left.K", [[1, 0], [0, 1]]), "cameras.left.K"),
    ("rig-K-nan", lambda e: _ds(e, "rig.json", "cameras.left.K[0][2]", NAN), "not valid JSON"),
    ("rig-K-str", lambda e: _ds(e, "rig.json", "cameras.right.K[0][0]", "40"), "cameras.right.K"),
    ("rig-focal-0", lambda e: _ds(e, "rig.json", "cameras.left.K[0][0]", 0), "positive focal"),
    ("rig-focal-neg", lambda e: _ds(e, "rig.json", "cameras.right.K[1][1]", -40), "positive focal"),
    ("rig-K-last-row", lambda e: _ds(e, "rig.json", "cameras.left.K[2]", [0, 0, 2]), "cameras.left.K"),
    ("rig-width-str", lambda e: _ds(e, "rig.json", "cameras.left.width_px", "32"), "cameras.left.width_px"),
    ("rig-width-0", lambda e: _ds(e, "rig.json", "cameras.left.width_px", 0), "cameras.left.width_px"),
    ("rig-height-float", lambda e: _ds(e, "rig.json", "cameras.top.height_px", 24.5), "cameras.top.height_px"),
    ("rig-pose-not-rigid", lambda e: _ds(e, "rig.json", "cameras.right.rig_from_cam[0][0]", 3.0), "rig_from_cam"),
    ("rig-pose-shape", lambda e: _ds(e, "rig.json", "cameras.left.rig_from_cam", [[1, 0, 0]]), "rig_from_cam"),
    ("rig-distortion", lambda e: _ds(e, "rig.json", "cameras.left.distortion", [0, 0]), "distortion"),
    ("frames-not-list", lambda e: e.json("frames.json", lambda d: {"0": d[0]}), "frames.json: expected a list"),
    ("frames-index-str", lambda e: _ds(e, "frames.json", "[1].index", "1"), "frames[1].index"),
    ("frames-index-dup", lambda e: _ds(e, "frames.json", "[1].index", 0), "unique frame indices"),
    ("frames-index-neg", lambda e: _ds(e, "frames.json", "[0].index", -1), "frames[0].index"),
    ("frames-index-huge", lambda e: _ds(e, "frames.json", "[0].index", 10**7), "frames[0].index"),
    ("frames-entry-str", lambda e: _ds(e, "frames.json", "[0]", "frame"), "frames[0]: expected an object"),
    ("frames-pose-missing", lambda e: _ds(e, "frames.json", "[1].world_from_cam.left", _DELETE),
     "frame 1 has no world_from_cam.left"),
    ("frames-pose-3x3", lambda e: _ds(e, "frames.json", "[0].world_from_cam.left", np.eye(3).tolist()),
     "world_from_cam.left"),
    ("frames-pose-inf", lambda e: _ds(e, "frames.json", "[0].world_from_cam.right[0][3]", "inf"),
     "world_from_cam.right"),
    ("frames-pose-scaled", lambda e: _ds(e, "frames.json", "[1].world_from_cam.left", (2 * np.eye(4)).tolist()),
     "world_from_cam.left"),
    ("frames-rig-pose", lambda e: _ds(e, "frames.json", "[0].world_from_rig", [[1, 2], [3, 4]]), "world_from_rig"),
    ("frames-stamp-str", lambda e: _ds(e, "frames.json", "[0].stamp_s", "now"), "stamp_s"),
]


def _img(e, cam, i, data=None, size=None):
    import cv2

    ds = e.copy_ds()
    p = ds / cam / f"{i:06d}.png"
    if data is not None:
        p.write_bytes(data)
    elif size is not None:
        cv2.imwrite(str(p), np.zeros(size, np.uint8))
    else:
        p.unlink()
    return ds


IMAGE_FAULTS = [  # faults of the images the stereo stage reads
    ("left-half-size", lambda e: _img(e, "left", 1, size=(H // 2, W // 2)), "left/000001.png: expected the 32x24"),
    ("right-wider", lambda e: _img(e, "right", 0, size=(H, W + 2)), "right/000000.png: expected the 32x24"),
    ("right-missing", lambda e: _img(e, "right", 1), "right/000001.png: missing image"),
    ("left-not-png", lambda e: _img(e, "left", 0, data=b"GIF89a not a png at all....."), "left/000000.png: not a PNG"),
    ("left-empty", lambda e: _img(e, "left", 1, data=b""), "left/000001.png: not a PNG"),
]


def _depth(e, i, arr=None, data=None):
    ds = e.copy_ds()
    p = ds / "depth" / f"{i:06d}.pfm"
    if data is not None:
        p.write_bytes(data)
    elif arr is not None:
        write_pfm(p, arr)
    else:
        p.unlink()
    return ds


DEPTH_FAULTS = [  # faults of the exact depth that `voxwalk map --depth gt` and `stereo --gt` read
    ("depth-missing", lambda e: _depth(e, 1), "depth/000001.pfm: missing depth"),
    ("depth-wrong-size", lambda e: _depth(e, 0, np.ones((H, W + 1), np.float32)), "depth/000000.pfm: expected a 32x24"),
    ("depth-rgb", lambda e: _depth(e, 0, np.ones((H, W, 3), np.float32)), "one-channel"),
    ("depth-truncated", lambda e: _depth(e, 1, data=(e.base["ds"] / "depth" / "000001.pfm").read_bytes()[:300]),
     "depth/000001.pfm: truncated PFM"),
    ("depth-not-pfm", lambda e: _depth(e, 0, data=b"P6\n32 24\n255\n" + bytes(100)), "depth/000000.pfm: not a PFM"),
    ("depth-scale-0", lambda e: _depth(e, 0, data=b"Pf\n32 24\n0\n" + bytes(4 * W * H)), "scale"),
    ("depth-size-0", lambda e: _depth(e, 0, data=b"Pf\n0 24\n-1\n"), "PFM size"),
]

OUT_FAULTS = [  # (id, make --out bad, expect); {in} is the command's input
    ("out-is-file", lambda e, inp: e.write("outfile", "x"), "exists and is not a folder"),
    ("out-is-input", lambda e, inp: inp, "is the input"),
    ("out-inside-input", lambda e, inp: inp / "sub", "is the input"),
    ("out-not-empty", lambda e, inp: e.write("full/old.txt", "keep me").parent, "not empty; pass --overwrite"),
    ("out-locked", lambda e, inp: _locked(e), "another voxwalk run"),
]


def _locked(e):
    out = e.tmp / "busy"
    (e.tmp / ".busy.lock").write_text(f"{os.getppid()} {__import__('socket').gethostname()}\n")
    return out


def _dataset_cases(cmd):
    cases = []
    for cid, make, expect in DATASET_FAULTS:
        cases.append((f"{cmd}-{cid}", make, expect))
    return cases


STEREO_OPTS = ["--window-half", "2", "--min-disparity", "1", "--num-disparities", "8", "--quiet"]
MAP_OPTS = ["--bounds-min", "0.5", "-1", "0", "--bounds-max", "3", "1", "1.5", "--resolution", "0.1", "--no-render",
            "--quiet"]


def stereo_table():
    t = []
    for cid, make, expect in DATASET_FAULTS + IMAGE_FAULTS:
        t.append((f"stereo-{cid}", lambda e, make=make: ["stereo", make(e), "--out", "{out}", *STEREO_OPTS], expect))
    for cid, make, expect in DEPTH_FAULTS:
        t.append((f"stereo-gt-{cid}", lambda e, make=make: ["stereo", make(e), "--out", "{out}", "--gt", *STEREO_OPTS],
                  expect))
    t += [
        ("stereo-no-input", lambda e: ["stereo", e.tmp / "nothing", "--out", "{out}"], "no such dataset"),
        ("stereo-not-dataset", lambda e: ["stereo", e.write("empty/x.txt", "").parent, "--out", "{out}"],
         "expected a voxwalk dataset"),
        ("stereo-zero-baseline", lambda e: _ds(e, "rig.json", "cameras.right.rig_from_cam", np.eye(4).tolist())
         and ["stereo", e.copy_ds(), "--out", "{out}", *STEREO_OPTS], "expected the right camera"),
        ("stereo-right-size", lambda e: _ds(e, "rig.json", "cameras.right.width_px", 30)
         and ["stereo", e.copy_ds(), "--out", "{out}", *STEREO_OPTS], "cameras.right: expected the left camera's size"),
        ("stereo-range-too-wide", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--window-half", "3",
                                             "--min-disparity", "30", "--num-disparities", "8", "--quiet"], "does not fit"),
        ("stereo-window-0", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--window-half", "0"], "window_half_px"),
        ("stereo-window-str", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--window-half", "abc"],
         "--window-half"),
        ("stereo-min-depth-nan", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--min-depth", "nan"],
         "--min-depth"),
        ("stereo-max-depth-inf", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--max-depth", "inf"],
         "--max-depth"),
        ("stereo-depth-order", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--min-depth", "5",
                                          "--max-depth", "2"], "max_depth_m"),
        ("stereo-ndisp-0", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--num-disparities", "0"],
         "--num-disparities"),
        ("stereo-matcher", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--matcher", "sgm"], "--matcher"),
        ("stereo-trinocular-no-top", lambda e: _ds(e, "dataset.json", "cameras", ["left", "right"])
         and ["stereo", e.copy_ds(), "--out", "{out}", "--trinocular", *STEREO_OPTS], "trinocular"),
        ("stereo-config-missing", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--config", e.tmp / "no.yaml"],
         "no.yaml: no such config file"),
        ("stereo-config-nan", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--config",
                                         e.write("c.yaml", "sharp_thd: .nan\n")], "c.yaml: sharp_thd: expected a finite"),
        ("stereo-config-unknown", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--config",
                                             e.write("c.yaml", "window: 3\n")], "unknown key 'window'"),
        ("stereo-config-binary", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--config",
                                            e.write("c.yaml", b"\xff\xfe\x00\x01")], "c.yaml: not a YAML text file"),
        ("stereo-config-list", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--config",
                                          e.write("c.yaml", "- 1\n- 2\n")], "expected a YAML mapping"),
        ("stereo-config-bad-yaml", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--config",
                                              e.write("c.yaml", "a: [1, 2\n")], "not valid YAML"),
        ("stereo-calibration-missing", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--calibration",
                                                  e.tmp / "cal.json", *STEREO_OPTS], "cal.json: no such calibration file"),
        ("stereo-calibration-format", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--calibration",
                                                 e.write("cal.json", "{}"), *STEREO_OPTS], "cal.json: format"),
        ("stereo-calibration-nan", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--calibration",
                                              e.write("cal.json", json.dumps(_bad_cal())), *STEREO_OPTS],
         "cal.json: left.K"),
        ("stereo-middlebury-calib", lambda e: ["stereo", _mb_scene(e, "ndisp=x"), "--out", "{out}"], "ndisp"),
        ("stereo-middlebury-missing", lambda e: ["stereo", _mb_scene(e, None), "--out", "{out}"], "missing field"),
        ("stereo-address-without-ray", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--address",
                                                  "127.0.0.1:6379", *STEREO_OPTS], "--address 127.0.0.1:6379"),
        ("stereo-ray-address-form", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--ray", "--address",
                                               "head-node", *STEREO_OPTS], "--address 'head-node'"),
        ("stereo-ray-unreachable", lambda e: ["stereo", e.copy_ds(), "--out", "{out}", "--ray", "--address",
                                              "127.0.0.1:1", *STEREO_OPTS], "--address 127.0.0.1:1"),
    ]
    t += [  # KITTI folders and ETH3D scenes (everything checked before the first frame is written)
        ("stereo-kitti-calib-nan", lambda e: ["stereo", _kitti(e, calib_fn=lambda c: c.replace("16 -4 0", "16 nan 0")),
                                              "--out", "{out}", *STEREO_OPTS], "000000.txt: P_rect_03: expected 12 finite"),
        ("stereo-kitti-calib-short", lambda e: ["stereo", _kitti(e, calib_fn=lambda c: c.replace(" 0 0 1 0\n", "\n", 1)),
                                                "--out", "{out}", *STEREO_OPTS], "P_rect_02: expected 12"),
        ("stereo-kitti-right-size", lambda e: ["stereo", _kitti(e, right_size=(H, W + 2)), "--out", "{out}",
                                               *STEREO_OPTS], "image_3/000000_10.png: expected the left image's size"),
        ("stereo-kitti-right-not-png", lambda e: ["stereo", _kitti(e, right_bytes=b"GIF89a not a png at all..."),
                                                  "--out", "{out}", *STEREO_OPTS], "image_3/000000_10.png: not a PNG"),
        ("stereo-kitti-gt-missing", lambda e: ["stereo", _kitti(e, gt=None), "--out", "{out}", "--gt", *STEREO_OPTS],
         "--gt given but there is no disp_occ_0/000000_10.png"),
        ("stereo-kitti-gt-size", lambda e: ["stereo", _kitti(e, gt=np.ones((H + 1, W), np.uint16)), "--out", "{out}",
                                            "--gt", *STEREO_OPTS], "disp_occ_0/000000_10.png: expected the left image"),
        ("stereo-kitti-gt-8bit", lambda e: ["stereo", _kitti(e, gt=np.ones((H, W), np.uint8)), "--out", "{out}",
                                            "--gt", *STEREO_OPTS], "expected a 16-bit single-channel PNG"),
        ("stereo-kitti-trinocular", lambda e: ["stereo", _kitti(e), "--out", "{out}", "--trinocular", *STEREO_OPTS],
         "KITTI has no top camera"),
        ("stereo-kitti-range-too-wide", lambda e: ["stereo", _kitti(e), "--out", "{out}", "--window-half", "3",
                                                   "--min-disparity", "30", "--num-disparities", "8", "--quiet"],
         "image_2/000000_10.png: disparity range"),
        ("stereo-kitti-out-is-input", lambda e: ["stereo", _kitti(e), "--out", e.tmp / "kitti" / "training",
                                                 *STEREO_OPTS], "is the input"),
        ("stereo-eth3d-mask-size", lambda e: ["stereo", _eth3d(e, mask_size=(H, W - 1)), "--out", "{out}", "--gt",
                                              *STEREO_OPTS], "mask0nocc.png: expected the size of im0.png"),
    ]
    for cid, make_out, expect in OUT_FAULTS:
        t.append((f"stereo-{cid}", lambda e, mo=make_out: ["stereo", e.copy_ds(), "--out", mo(e, e.copy_ds()),
                                                           *STEREO_OPTS], expect))
    return t


def _kitti(e, calib_fn=None, right_size=None, right_bytes=None, gt=_DELETE):
    """A one-frame KITTI 2015 training folder (``gt``: the disp_occ_0 array; None: no ground truth)."""
    import cv2

    base = e.tmp / "kitti" / "training"
    for d in ("image_2", "image_3", "calib_cam_to_cam", "disp_occ_0"):
        (base / d).mkdir(parents=True, exist_ok=True)
    img = np.random.default_rng(2).integers(0, 255, (H, W), dtype=np.uint8)
    cv2.imwrite(str(base / "image_2" / "000000_10.png"), img)
    if right_bytes is not None:
        (base / "image_3" / "000000_10.png").write_bytes(right_bytes)
    else:
        cv2.imwrite(str(base / "image_3" / "000000_10.png"),
                    np.roll(img, -4, axis=1) if right_size is None else np.zeros(right_size, np.uint8))
    calib = "P_rect_02: 40 0 16 0 0 40 12 0 0 0 1 0\nP_rect_03: 40 0 16 -4 0 40 12 0 0 0 1 0\n"
    (base / "calib_cam_to_cam" / "000000.txt").write_text(calib_fn(calib) if calib_fn else calib)
    if gt is _DELETE:
        gt = np.full((H, W), 4 * 256, np.uint16)
    if gt is None:
        shutil.rmtree(base / "disp_occ_0")
    else:
        cv2.imwrite(str(base / "disp_occ_0" / "000000_10.png"), gt)
    return e.tmp / "kitti"


def _eth3d(e, mask_size=(H, W)):
    """An ETH3D-style two-view scene (grey im0.png, calib.txt, disp0GT.pfm, mask0nocc.png)."""
    import cv2

    sc = _mb_scene(e, "ndisp=8")
    write_pfm(sc / "disp0GT.pfm", np.full((H, W), 4.0, np.float32))
    cv2.imwrite(str(sc / "mask0nocc.png"), np.full(mask_size, 255, np.uint8))
    return sc


def _bad_cal():
    cal = {"format": "voxwalk-calibration", "version": 1, "image_size_px": [W, H],
           "left": {"K": [[F_PX, 0, 1], [0, F_PX, 1], [0, 0, 1]], "distortion": [0] * 5},
           "right": {"K": [[F_PX, 0, 1], [0, F_PX, 1], [0, 0, 1]], "distortion": [0] * 5},
           "R": np.eye(3).tolist(), "T_m": [-0.1, 0, 0],
           "rectification": {"R1": np.eye(3).tolist(), "R2": np.eye(3).tolist(),
                             "P1": [[F_PX, 0, 1, 0], [0, F_PX, 1, 0], [0, 0, 1, 0]],
                             "P2": [[F_PX, 0, 1, -4], [0, F_PX, 1, 0], [0, 0, 1, 0]]}}
    cal["left"]["K"][0][0] = "forty"
    return cal


def _mb_scene(e, ndisp):
    import cv2

    sc = e.tmp / "mb"
    sc.mkdir(exist_ok=True)
    img = np.random.default_rng(1).integers(0, 255, (H, W), dtype=np.uint8)
    cv2.imwrite(str(sc / "im0.png"), img)
    cv2.imwrite(str(sc / "im1.png"), img)
    text = f"cam0=[40 0 16; 0 40 12; 0 0 1]\ncam1=[40 0 16; 0 40 12; 0 0 1]\ndoffs=0\nbaseline=100\nwidth={W}\nheight={H}\n"
    if ndisp:
        text += ndisp + "\n"
    (sc / "calib.txt").write_text(text)
    return sc


def map_table():
    t = []
    for cid, make, expect in DATASET_FAULTS:
        t.append((f"map-{cid}", lambda e, make=make: ["map", make(e), "--out", "{out}", *MAP_OPTS], expect))
    for cid, make, expect in DEPTH_FAULTS:
        t.append((f"map-{cid}", lambda e, make=make: ["map", make(e), "--out", "{out}", *MAP_OPTS], expect))
    for cid, make_out, expect in OUT_FAULTS:
        t.append((f"map-{cid}", lambda e, mo=make_out: ["map", e.copy_ds(), "--out", mo(e, e.copy_ds()), *MAP_OPTS],
                  expect))

    def stereo_dir(e, fn):
        st = e.tmp / "st"
        shutil.copytree(e.base["stereo"], st)
        fn(st)
        return ["map", e.copy_ds(), "--stereo", st, "--out", "{out}", *MAP_OPTS]

    t += [
        ("map-stereo-missing-frame", lambda e: stereo_dir(e, lambda st: (st / "depth" / "000001.pfm").unlink()),
         "st/depth/000001.pfm: missing depth"),
        ("map-stereo-wrong-size", lambda e: stereo_dir(e, lambda st: write_pfm(st / "depth" / "000000.pfm",
                                                                               np.ones((H + 1, W), np.float32))),
         "st/depth/000000.pfm: expected a 32x24"),
        ("map-stereo-no-depth-dir", lambda e: stereo_dir(e, lambda st: shutil.rmtree(st / "depth")), "no depth/ folder"),
        ("map-out-is-stereo-input", lambda e: ["map", e.copy_ds(), "--stereo", e.base["stereo"], "--out",
                                               e.base["stereo"], *MAP_OPTS], "is the input"),
        ("map-bounds-nan", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--bounds-min", "nan", "0", "0"],
         "--bounds-min"),
        ("map-bounds-order", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--bounds-min", "3", "0", "0",
                                        "--bounds-max", "1", "1", "1"], "bounds_min_m < bounds_max_m"),
        ("map-resolution-0", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--resolution", "0"], "resolution_m"),
        ("map-resolution-inf", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--resolution", "inf"],
         "--resolution"),
        ("map-memory-cap", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--bounds-min", "0", "0", "0",
                                      "--bounds-max", "100", "100", "10", "--resolution", "0.01"], "max_memory_mb"),
        ("map-p-thd-range", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--p-thd", "1.5"], "p_thd"),
        ("map-p-thd-nan", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--p-thd", "nan"], "--p-thd"),
        ("map-band-order", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--band-min", "4", "--band-max", "2"],
         "band_max_m"),
        ("map-frame-step-0", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--frame-step", "0"], "frame_step"),
        ("map-depth-choice", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--depth", "lidar"], "--depth"),
        ("map-gt-with-stereo", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--depth", "gt", "--stereo",
                                          e.base["stereo"]], "--stereo DIR given with --depth gt"),
        ("map-no-out", lambda e: ["map", e.copy_ds()], "expected DATASET and --out"),
        ("map-config-inf", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--config",
                                      e.write("m.yaml", "band_min_m: .inf\n")], "m.yaml: band_min_m: expected a finite"),
        ("map-config-type", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--config",
                                       e.write("m.yaml", "resolution_m: abc\n")], "m.yaml: resolution_m: expected a number"),
        ("map-render-missing", lambda e: ["map", "--render", e.tmp / "none.npz"], "none.npz: no such map file"),
        ("map-rerun-suffix", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--rerun", e.tmp / "r.txt", *MAP_OPTS],
         "expected a file name ending in .rrd"),
        ("map-rerun-in-out", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--rerun", "{out}/r.rrd", *MAP_OPTS],
         "inside --out"),
        ("map-rerun-in-input", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--rerun", e.copy_ds() / "r.rrd",
                                          *MAP_OPTS], "inside the input"),
        ("map-rerun-folder", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--rerun",
                                        e.write("r.rrd/x", "").parent, *MAP_OPTS], "is a folder"),
        ("map-bounds-min-only", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--bounds-min", "0", "0", "0",
                                           "--no-render", "--quiet"], "bounds_max_m"),
        ("map-config-bounds-one-null", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--config",
                                                  e.write("m.yaml", "bounds_min_m: null\nbounds_max_m: [3, 1, 1]\n")],
         "bounds_max_m"),
        ("map-config-bounds-nan", lambda e: ["map", e.copy_ds(), "--out", "{out}", "--config",
                                             e.write("m.yaml", "bounds_min_m: [.nan, 0, 0]\nbounds_max_m: [3, 1, 1]\n")],
         "m.yaml: bounds_min_m"),
    ]
    return t


def _npz(e, **over):
    z = dict(np.load(e.base["map"]))
    for k, v in over.items():
        if v is _DELETE:
            del z[k]
        else:
            z[k] = v
    p = e.tmp / "m.npz"
    np.savez(p, **z)
    return p


MAP_NPZ_FAULTS = [
    ("npz-missing", lambda e: e.tmp / "none.npz", "none.npz: no such map file"),
    ("npz-not-zip", lambda e: e.write("m.npz", b"PK\x03\x04 broken zip"), "m.npz: not a voxwalk map.npz"),
    ("npz-text", lambda e: e.write("m.npz", "hello"), "m.npz: not a voxwalk map.npz"),
    ("npz-npy", lambda e: (np.save(e.tmp / "m.npy", np.zeros(3)), e.tmp / "m.npy")[1], "not a voxwalk map.npz"),
    ("npz-format", lambda e: _npz(e, format=np.array("other")), "format"),
    ("npz-no-labels", lambda e: _npz(e, labels=_DELETE), "missing key 'labels'"),
    ("npz-labels-range", lambda e: _npz(e, labels=np.full((6, 5, 20), 9, np.uint8)), "labels: expected values 0..5"),
    ("npz-labels-dtype", lambda e: _npz(e, labels=np.zeros((6, 5, 20), np.float32)), "labels"),
    ("npz-labels-shape", lambda e: _npz(e, labels=np.zeros((6, 5, 19), np.uint8)), "labels"),
    ("npz-cnt-shape", lambda e: _npz(e, cnt_vacant=np.zeros((2, 2, 2), np.uint16)), "cnt_vacant"),
    ("npz-cnt-dtype", lambda e: _npz(e, cnt_occupied=np.zeros((6, 5, 20), np.uint32)), "cnt_occupied"),
    ("npz-origin-nan", lambda e: _npz(e, origin_m=np.array([np.nan, 0, 0])), "origin_m: expected finite"),
    ("npz-resolution-0", lambda e: _npz(e, resolution_m=np.float64(0)), "resolution_m"),
    ("npz-resolution-str", lambda e: _npz(e, resolution_m=np.array("0.1")), "resolution_m"),
    ("npz-shape-huge", lambda e: _npz(e, shape=np.array([10**6, 10**6, 10**6])), "shape"),
    ("npz-shape-len", lambda e: _npz(e, shape=np.array([6, 5])), "shape"),
    ("npz-p-thd", lambda e: _npz(e, p_thd=np.float64(2.0)), "p_thd"),
    ("npz-version", lambda e: _npz(e, version=np.array(3)), "version"),
]


def plan_table():
    t = []
    for cid, make, expect in MAP_NPZ_FAULTS:
        t.append((f"plan-{cid}", lambda e, make=make: ["plan", make(e), "--out", "{out}"], expect))
    for cid, make_out, expect in OUT_FAULTS[:1] + OUT_FAULTS[3:]:
        t.append((f"plan-{cid}", lambda e, mo=make_out: ["plan", e.base["map"], "--out", mo(e, e.tmp)], expect))
    t += [
        ("plan-out-is-map", lambda e: ["plan", e.base["map"], "--out", e.base["map"]], "exists and is not a folder"),
        ("plan-goal-nan", lambda e: ["plan", e.base["map"], "--out", "{out}", "--goal-x", "nan"], "--goal-x"),
        ("plan-goal-inf", lambda e: ["plan", e.base["map"], "--out", "{out}", "--goal-x", "inf"], "--goal-x"),
        ("plan-start-nan", lambda e: ["plan", e.base["map"], "--out", "{out}", "--start", "0", "nan"], "--start"),
        ("plan-lookahead-0", lambda e: ["plan", e.base["map"], "--out", "{out}", "--lookahead", "0"], "--lookahead"),
        ("plan-p-thd", lambda e: ["plan", e.base["map"], "--out", "{out}", "--p-thd", "-0.1"], "--p-thd"),
        ("plan-min-obs", lambda e: ["plan", e.base["map"], "--out", "{out}", "--min-observations", "-1"],
         "--min-observations"),
        ("plan-config-nan", lambda e: ["plan", e.base["map"], "--out", "{out}", "--config",
                                       e.write("p.yaml", "height_margin_m: .nan\n")], "p.yaml: height_margin_m"),
        ("plan-robot-unknown", lambda e: ["plan", e.base["map"], "--out", "{out}", "--robot", "nobody"], "nobody"),
        ("plan-scene-missing", lambda e: ["plan", e.base["map"], "--out", "{out}", "--scene", e.tmp / "s.yaml"],
         "s.yaml: no such scene file"),
        ("plan-no-out", lambda e: ["plan", e.base["map"]], "Missing option '--out'"),
        ("plan-map-folder", lambda e: ["plan", e.write("d.npz/x", "").parent, "--out", "{out}"], "d.npz"),
        ("plan-bt-missing", lambda e: ["plan", e.tmp / "none.bt", "--out", "{out}"], "none.bt: no such OctoMap file"),
        ("plan-bt-not-octomap", lambda e: ["plan", e.write("m.bt", "# not an octree\n"), "--out", "{out}"],
         "m.bt: not an OctoMap binary tree"),
        ("plan-config-unknown", lambda e: ["plan", e.base["map"], "--out", "{out}", "--config",
                                           e.write("p.yaml", "movable: {p_thd: 0.5, colour: red}\n")],
         "unknown key 'movable.colour'"),
    ]
    return t


def _plan_num(path, value):
    return lambda e: ["walk", e.plan(_set(path, value)), "--out", "{out}", "--quiet"]


PLAN_NUMBER_KEYS = ["steps[0].foot.x_m", "steps[1].foot.y_m", "steps[2].foot.yaw_rad", "steps[0].single_support_s",
                    "steps[1].double_support_s", "steps[0].waist_height_m", "steps[1].torso_yaw_rad",
                    "steps[2].torso_pitch_rad", "steps[0].neck_pitch_rad", "steps[1].step_length_m",
                    "start.x_m", "start.yaw_rad", "initial_waist_height_m"]


def walk_table():
    t = []
    for key in PLAN_NUMBER_KEYS:
        for label, v in (("nan", NAN), ("inf", "__INF__"), ("str", "abc")):
            if label == "nan":  # json.dumps writes NaN: not JSON, refused by the reader itself
                t.append((f"walk-plan-{key}-{label}", _plan_num(key, v), "not valid JSON"))
            else:
                t.append((f"walk-plan-{key}-{label}", _plan_num(key, v), key.split(".")[-1]))
    t += [
        ("walk-plan-ss-huge", _plan_num("steps[0].single_support_s", 1e7), "steps[0].single_support_s"),
        ("walk-plan-ss-neg", _plan_num("steps[0].single_support_s", -1), "steps[0].single_support_s"),
        ("walk-plan-ds-neg", _plan_num("steps[1].double_support_s", -0.1), "steps[1].double_support_s"),
        ("walk-plan-waist-0", _plan_num("steps[0].waist_height_m", 0), "steps[0].waist_height_m"),
        ("walk-plan-x-far", _plan_num("steps[0].foot.x_m", 1e9), "steps[0].foot.x_m"),
        ("walk-plan-free-str", _plan_num("steps[0].free_height_m", "high"), "steps[0].free_height_m"),
        ("walk-plan-index-str", _plan_num("steps[0].index", "0"), "steps[0].index"),
        ("walk-plan-foot-side", _plan_num("steps[0].swing_foot", "middle"), "steps[0].swing_foot"),
        ("walk-plan-arms", _plan_num("steps[0].arms", "up"), "steps[0].arms"),
        ("walk-plan-unknown-key", _plan_num("steps[0].speed", 1), "unknown key 'speed'"),
        ("walk-plan-missing-key", _plan_num("steps[0].waist_height_m", _DELETE), "missing 'waist_height_m'"),
        ("walk-plan-foot-list", _plan_num("steps[0].foot", [0, 0]), "steps[0].foot"),
        ("walk-plan-steps-dict", _plan_num("steps", {}), "steps: expected a list"),
        ("walk-plan-step-str", _plan_num("steps[1]", "step"), "steps[1]: expected an object"),
        ("walk-plan-stop-nan-str", _plan_num("stop", {"x_m": "far", "reason": "x"}), "stop.x_m"),
        ("walk-plan-stop-reason", _plan_num("stop", {"x_m": 1.0, "reason": 3}), "stop.reason"),
        ("walk-plan-robot-list", _plan_num("robot", ["talos"]), "robot"),
        ("walk-plan-version", _plan_num("version", 3), "version"),
        ("walk-plan-version-bool", _plan_num("version", True), "version"),
        ("walk-plan-stop-kind", _plan_num("stop", {"x_m": 1.0, "reason": "x", "kind": "tired"}), "stop.kind"),
        ("walk-plan-stop-y-str", _plan_num("stop", {"x_m": 1.0, "reason": "x", "y_m": "left"}), "stop.y_m"),
        ("walk-plan-posture-class", _plan_num("steps[0].posture_class", -1), "steps[0].posture_class"),
        ("walk-plan-posture-class-float", _plan_num("steps[0].posture_class", 1.5), "steps[0].posture_class"),
        ("walk-plan-clearance-str", _plan_num("steps[1].body_clearance_m", "x"), "steps[1].body_clearance_m"),
        ("walk-plan-goal-str", _plan_num("goal", {"x_m": "far", "y_m": 0.0}), "goal.x_m"),
        ("walk-plan-goal-list", _plan_num("goal", [1.0, 0.0]), "goal: expected null or an object"),
        ("walk-plan-path-pair", _plan_num("path", [[0.0, 0.0]]), "path[0]"),
        ("walk-plan-path-str", _plan_num("path", [[0.0, "y", 0.0]]), "path[0].y_m"),
        ("walk-plan-format", _plan_num("format", "x"), "format"),
        ("walk-plan-too-long", lambda e: ["walk", e.plan(lambda d: d.update(steps=[dict(d["steps"][0], index=k)
                                                                                    for k in range(3000)])),
                                          "--out", "{out}"], "at most 2000 steps"),
        ("walk-plan-too-slow", lambda e: ["walk", e.plan(lambda d: d.update(steps=[
            dict(d["steps"][0], index=k, single_support_s=9.0) for k in range(500)])), "--out", "{out}"],
         "at most 3600 s"),
        ("walk-plan-arm-nan", lambda e: ["walk", e.plan(lambda d: d.update(arm_motion={
            "start_s": 1.0, "duration_s": "x", "offsets_rad": {}})), "--out", "{out}"], "arm_motion.duration_s"),
        ("walk-plan-binary", lambda e: ["walk", e.write("plan.json", b"\x89PNG\r\n\x1a\n\x00"), "--out", "{out}"],
         "plan.json: not valid JSON"),
        ("walk-plan-list", lambda e: ["walk", e.write("plan.json", "[1, 2]"), "--out", "{out}"],
         "plan.json: expected a JSON object"),
        ("walk-plan-missing", lambda e: ["walk", e.tmp / "none.json", "--out", "{out}"], "none.json: no such plan file"),
        ("walk-plan-folder", lambda e: ["walk", e.write("d.json/x", "").parent, "--out", "{out}"], "got a folder"),
        ("walk-spec-missing", lambda e: ["walk", e.tmp / "none.yaml", "--out", "{out}"], "none.yaml: no such walk spec"),
        ("walk-spec-steps-huge", lambda e: ["walk", e.spec(_set("segments", [{"steps": 1e8}])), "--out", "{out}"],
         "segments[0].steps"),
        ("walk-spec-distance-huge", lambda e: ["walk", e.spec(_set("segments", [{"distance_m": 1e6}])), "--out",
                                               "{out}"], "segments[0].distance_m"),
        ("walk-spec-steps-total", lambda e: ["walk", e.spec(_set("segments", [{"steps": 1500}, {"steps": 1500}])),
                                             "--out", "{out}"], "at most 2000 steps"),
        ("walk-spec-ss-neg", lambda e: ["walk", e.spec(_set("single_support_s", -1)), "--out", "{out}"],
         "single_support_s"),
        ("walk-spec-ss-huge", lambda e: ["walk", e.spec(_set("single_support_s", 1e7)), "--out", "{out}"],
         "single_support_s"),
        ("walk-spec-ds-nan", lambda e: ["walk", e.spec(_set("double_support_s", NAN)), "--out", "{out}"],
         "double_support_s"),
        ("walk-spec-step-str", lambda e: ["walk", e.spec(_set("step_length_m", "long")), "--out", "{out}"],
         "step_length_m"),
        ("walk-spec-step-0", lambda e: ["walk", e.spec(_set("step_length_m", 0)), "--out", "{out}"], "step_length_m"),
        ("walk-spec-start-inf", lambda e: ["walk", e.spec(_set("start", {"x_m": INF})), "--out", "{out}"],
         "start.x_m"),
        ("walk-spec-yaw-str", lambda e: ["walk", e.spec(_set("segments", [{"torso_yaw_rad": "x"}])), "--out",
                                         "{out}"], "segments[0].torso_yaw_rad"),
        ("walk-spec-drop-nan", lambda e: ["walk", e.spec(_set("segments", [{"waist_drop_m": NAN}])), "--out",
                                          "{out}"], "segments[0].waist_drop_m"),
        ("walk-spec-arms", lambda e: ["walk", e.spec(_set("segments", [{"arms": "up"}])), "--out", "{out}"],
         "segments[0].arms"),
        ("walk-spec-first-foot", lambda e: ["walk", e.spec(_set("first_foot", "both")), "--out", "{out}"],
         "first_foot"),
        ("walk-spec-unknown", lambda e: ["walk", e.spec(_set("speed", 2)), "--out", "{out}"], "unknown key 'speed'"),
        ("walk-spec-format", lambda e: ["walk", e.spec(_set("format", "x")), "--out", "{out}"], "format"),
        ("walk-spec-arm-motion", lambda e: ["walk", e.spec(_set("arm_motion", {"start_s": 1, "duration_s": 1,
                                                                               "offsets_rad": {"j": INF}})),
                                            "--out", "{out}"], "arm_motion.offsets_rad.j"),
        ("walk-spec-walk-list", lambda e: ["walk", e.spec(_set("walk", [1])), "--out", "{out}"], "walk: expected"),
        ("walk-config-nan", lambda e: ["walk", e.plan(), "--out", "{out}", "--config",
                                       e.write("w.yaml", "dt_s: .nan\n")], "w.yaml: dt_s: expected a finite"),
        ("walk-config-unknown", lambda e: ["walk", e.plan(), "--out", "{out}", "--config",
                                           e.write("w.yaml", "speed: 1\n")], "unknown key 'speed'"),
        ("walk-spec-walk-nan", lambda e: ["walk", e.spec(_set("walk", {"dt_s": NAN})), "--out", "{out}"], "dt_s"),
        ("walk-envelope-robot", lambda e: ["walk", e.plan(), "--out", "{out}", "--robot", "hrp2_envelope"],
         "size envelope"),
        ("walk-scene-missing", lambda e: ["walk", e.plan(), "--out", "{out}", "--scene", "nowhere"],
         "unknown scene 'nowhere'"),
    ]
    for cid, make_out, expect in OUT_FAULTS[:1] + OUT_FAULTS[3:]:
        t.append((f"walk-{cid}", lambda e, mo=make_out: ["walk", e.plan(), "--out", mo(e, e.tmp)], expect))
    t.append(("walk-out-inside-plan-folder", lambda e: ["walk", e.plan(name="p/plan.json"), "--out", e.tmp / "p"],
              "holds the input"))
    return t


SCENE_NUMBER_KEYS = ["start_yaw_rad", "start_xy_m[1]", "floor.texel_m", "floor.size_m[0]", "gates[0].distance_m",
                     "gates[0].width_m", "gates[0].height_m", "gates[0].thickness_m", "gates[0].opening.width_m",
                     "gates[0].opening.bottom_m", "boxes[0].center_m[2]", "boxes[0].size_m[1]", "boxes[0].yaw_rad",
                     "trajectory.radius_m", "trajectory.end_xy_m[0]"]


def capture_table():
    t = []
    for key in SCENE_NUMBER_KEYS:
        for label, v in (("nan", NAN), ("inf", -INF)):
            t.append((f"capture-scene-{key}-{label}",
                      lambda e, key=key, v=v: ["capture", "--scene", e.scene(_set(key, v)), "--out", "{out}", "--quiet"],
                      f"scene.yaml: {key}: expected a finite number"))
    t += [
        ("capture-scene-opening-too-wide", lambda e: ["capture", "--scene", e.scene(_set("gates[0].opening.width_m", 2.5)),
                                                      "--out", "{out}"], "gates[0].opening.width_m"),
        ("capture-scene-str", lambda e: ["capture", "--scene", e.scene(_set("gates[0].distance_m", "four")),
                                         "--out", "{out}"], "gates[0].distance_m: expected a number"),
        ("capture-scene-unknown", lambda e: ["capture", "--scene", e.scene(_set("clouds", 3)), "--out", "{out}"],
         "unknown key 'clouds'"),
        ("capture-scene-frames-0", lambda e: ["capture", "--scene", e.scene(_set("trajectory.frames", 0)),
                                              "--out", "{out}"], "trajectory.frames"),
        ("capture-scene-binary", lambda e: ["capture", "--scene", e.write("scene.yaml", b"\x00\xff\xfe"),
                                            "--out", "{out}"], "scene.yaml: not a YAML text file"),
        ("capture-scene-unknown-name", lambda e: ["capture", "--scene", "atlantis", "--out", "{out}"],
         "unknown scene 'atlantis'"),
        ("capture-frames-0", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--frames", "0"],
         "frames: expected at least 1 frame"),
        ("capture-frames-huge", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--frames", "10000000"],
         "frames: expected at most 100000 frames"),
        ("capture-noise-nan", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--noise-std", "nan"],
         "--noise-std"),
        ("capture-noise-neg", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--noise-std", "-1"],
         "--noise-std"),
        ("capture-seed-neg", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--seed", "-1"], "--seed"),
        ("capture-trajectory", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--trajectory", "zigzag"],
         "--trajectory"),
        ("capture-config-nan", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--config",
                                          e.write("c.yaml", "near_m: .nan\n")], "c.yaml: near_m: expected a finite"),
        ("capture-config-seed", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--config",
                                           e.write("c.yaml", "seed: -3\n")], "seed"),
        ("capture-robot-unknown", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--robot", "nobody"],
         "nobody"),
        ("capture-robot-nan", lambda e: ["capture", "--scene", "gates", "--out", "{out}", "--robot",
                                         e.write("r.yaml", "name: r\nrig: {baseline_m: .nan}\n")],
         "r.yaml: rig.baseline_m: expected a finite"),
        ("capture-no-scene", lambda e: ["capture", "--out", "{out}"], "Missing option '--scene'"),
        ("capture-out-is-file", lambda e: ["capture", "--scene", "gates", "--out", e.write("outfile", "x")],
         "Invalid value for '--out'"),
    ]
    return t


def run_table():
    return [
        ("run-out-is-file", lambda e: ["run", "--out", e.write("outfile", "x")], "Invalid value for '--out'"),
        ("run-out-not-empty", lambda e: ["run", "--out", e.write("full/old.txt", "x").parent], "not empty"),
        ("run-out-locked", lambda e: ["run", "--out", _locked(e)], "another voxwalk run"),
        ("run-scene-nan", lambda e: ["run", "--scene", e.scene(_set("start_yaw_rad", NAN)), "--out", "{out}"],
         "start_yaw_rad: expected a finite"),
        ("run-steps-0", lambda e: ["run", "--out", "{out}", "--steps-per-cycle", "0"], "--steps-per-cycle"),
        ("run-cycles-huge", lambda e: ["run", "--out", "{out}", "--max-cycles", "100000000"], "--max-cycles"),
        ("run-depth", lambda e: ["run", "--out", "{out}", "--depth", "radar"], "--depth"),
        ("run-config-nan", lambda e: ["run", "--out", "{out}", "--config",
                                      e.write("r.yaml", "plan: {goal_x_m: .nan}\n")], "r.yaml: plan.goal_x_m"),
        ("run-config-unknown", lambda e: ["run", "--out", "{out}", "--config", e.write("r.yaml", "speed: 3\n")],
         "unknown key 'speed'"),
        ("run-no-out", lambda e: ["run"], "Missing option '--out'"),
        ("run-goal-nan", lambda e: ["run", "--out", "{out}", "--goal", "nan", "0"], "--goal"),
        ("run-goal-yaw-inf", lambda e: ["run", "--out", "{out}", "--goal", "1", "0", "--goal-yaw", "inf"],
         "--goal-yaw"),
        ("run-goal-yaw-alone", lambda e: ["run", "--out", "{out}", "--goal-yaw", "1"], "--goal-yaw: expected a --goal"),
        ("run-goal-from-scene-none", lambda e: ["run", "--out", "{out}", "--goal-from-scene"],
         "has no navigation block"),
    ]


def calibrate_table():
    return [
        ("calibrate-min-views-0", lambda e: ["calibrate", e.copy_ds(), "--out", e.tmp / "c.json", "--min-views", "0"],
         "--min-views"),
        ("calibrate-square-nan", lambda e: ["calibrate", e.copy_ds(), "--out", e.tmp / "c.json", "--square", "nan"],
         "--square"),
        ("calibrate-square-0", lambda e: ["calibrate", e.copy_ds(), "--out", e.tmp / "c.json", "--square", "0"],
         "--square"),
        ("calibrate-pattern-1", lambda e: ["calibrate", e.copy_ds(), "--out", e.tmp / "c.json", "--pattern", "1", "6"],
         "--pattern"),
        ("calibrate-no-input", lambda e: ["calibrate", e.tmp / "none", "--out", e.tmp / "c.json"], "none: no such folder"),
        ("calibrate-no-pairs", lambda e: ["calibrate", e.write("x/left/a.txt", "").parent.parent, "--out",
                                          e.tmp / "c.json"], "expected left/ and right/"),
        ("calibrate-out-is-folder", lambda e: ["calibrate", e.copy_ds(), "--out", e.copy_ds()], "is a folder"),
        ("calibrate-out-in-input", lambda e: ["calibrate", e.copy_ds(), "--out", e.copy_ds() / "c.json"],
         "inside the input"),
        ("calibrate-out-no-parent", lambda e: ["calibrate", e.copy_ds(), "--out", e.tmp / "a" / "b" / "c.json"],
         "cannot write in"),
        ("calibrate-not-found", lambda e: ["calibrate", e.copy_ds(), "--out", e.tmp / "c.json", "--quiet"],
         "found in both images of only 0 of 2 pairs"),
        ("calibrate-unreadable", lambda e: (_img(e, "right", 0, data=b"junk"), ["calibrate", e.copy_ds(), "--out",
                                                                                e.tmp / "c.json", "--quiet"])[1],
         "right/000000.png: missing or unreadable"),
    ]


def eval_table():
    return [
        ("eval-map-missing", lambda e: ["eval", "map", e.tmp / "none.npz", "--scene", "gates"], "no such map file"),
        ("eval-map-labels", lambda e: ["eval", "map", _npz(e, labels=np.full((6, 5, 20), 7, np.uint8)), "--scene",
                                       "gates"], "labels"),
        ("eval-map-scene", lambda e: ["eval", "map", e.base["map"], "--scene", e.scene(_set("boxes[0].yaw_rad", INF))],
         "boxes[0].yaw_rad"),
        ("eval-map-p-thd", lambda e: ["eval", "map", e.base["map"], "--scene", "gates", "--p-thd", "nan"], "--p-thd"),
        ("eval-map-tolerance", lambda e: ["eval", "map", e.base["map"], "--scene", "gates", "--tolerance-vox", "-1"],
         "--tolerance-vox"),
        ("eval-stereo-missing", lambda e: ["eval", "stereo", e.tmp / "none", e.copy_ds()], "no such stereo output"),
        ("eval-stereo-pfm", lambda e: ["eval", "stereo", e.write("p.pfm", b"Pf\n4 4\n-1\n\x00"),
                                       e.write("g.pfm", b"Pf\n4 4\n-1\n\x00")], "p.pfm: truncated PFM"),
        ("eval-stereo-no-gt", lambda e: ["eval", "stereo", e.write("p.pfm", b"Pf\n1 1\n-1\n\x00\x00\x00\x00"),
                                         e.tmp / "g"], "expected a ground-truth disparity PFM"),
    ]


def cli_table():
    return [
        ("cli-unknown-command", lambda e: ["flyover"], "No such command 'flyover'"),
        ("cli-unknown-option", lambda e: ["--bogus"], "No such option"),
        ("cli-arch", lambda e: ["--arch", "tpu", "map"], "--arch"),
        ("cli-map-unknown-option", lambda e: ["map", "--bogus"], "voxwalk map: No such option"),
        ("cli-stereo-missing-out", lambda e: ["stereo", e.copy_ds()], "voxwalk stereo: Missing option '--out'"),
        ("cli-walk-missing-arg", lambda e: ["walk", "--out", "{out}"], "Missing argument"),
        ("cli-eval-unknown", lambda e: ["eval", "walk"], "No such command 'walk'"),
        ("cli-plan-extra-arg", lambda e: ["plan", "a", "b", "--out", "{out}"], "unexpected extra argument"),
    ]


TABLES = {"stereo": stereo_table(), "map": map_table(), "plan": plan_table(), "walk": walk_table(),
          "capture": capture_table(), "run": run_table(), "calibrate": calibrate_table(), "eval": eval_table(),
          "cli": cli_table()}
CASES = [c for t in TABLES.values() for c in t]


def test_battery_size():
    ids = [c[0] for c in CASES]
    assert len(ids) == len(set(ids))
    assert len(CASES) >= 150, len(CASES)
    assert all(len(TABLES[k]) >= 5 for k in TABLES)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_refused(case, base, tmp_path):
    cid, setup, expect = case
    env = Env(tmp_path, base)
    args = setup(env)
    run_bad(env, args, expect, tmp_path / "out")
