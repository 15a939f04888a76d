"""Property-based tests (hypothesis) of the readers: whatever the input, a reader returns a value
whose every number is finite and in range, or raises a one-line VoxwalkError; nothing else."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from voxwalk.config import from_dict
from voxwalk.errors import VoxwalkError
from voxwalk.formats.plan import (MAX_SINGLE_SUPPORT_S, MAX_STEPS, MAX_WALK_DURATION_S, Plan, plan_from_json)
from voxwalk.scene import SceneConfig

from .test_bad_inputs import plan_dict, scene_dict, spec_dict

SETTINGS = settings(max_examples=int(__import__("os").environ.get("VOXWALK_HYPOTHESIS_EXAMPLES", "150")), deadline=None, suppress_health_check=[HealthCheck.too_slow])

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-10**12, max_value=10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5),
    st.sampled_from([0, -1, 1e308, -1e-300, "nan", "1.0", "left", "folded", "standard", [], {}]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=8)


def _paths(d, prefix=()):
    """Every (path) to a value inside nested dicts/lists."""
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


@st.composite
def mutated(draw, base):
    """``base`` with 1-3 values replaced by arbitrary ones (or deleted)."""
    d = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(d)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        cur = d
        for k in path[:-1]:
            cur = cur[k]
        if draw(st.booleans()) and isinstance(cur, dict):
            del cur[path[-1]]
        else:
            cur[path[-1]] = draw(values)
    return d


def _numbers(obj):
    if isinstance(obj, bool):
        return
    if isinstance(obj, (int, float)):
        yield obj
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from _numbers(getattr(obj, f.name))
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)


def _one_line(e: Exception):
    msg = str(e)
    assert msg and "\n" not in msg


@SETTINGS
@given(mutated(scene_dict()))
def test_scene_reader(data):
    try:
        sc = from_dict(SceneConfig, data, source="scene.yaml")
    except VoxwalkError as e:
        _one_line(e)
        assert str(e).startswith("scene.yaml: ")
        return
    assert all(math.isfinite(v) for v in _numbers(sc))
    for g in sc.gates:
        assert g.width_m > 0 and g.height_m > 0 and g.thickness_m > 0
    for b in sc.boxes:
        assert min(b.size_m) > 0


@SETTINGS
@given(mutated(plan_dict()))
def test_plan_reader(data):
    try:
        plan = plan_from_json(data, "plan.json")
    except VoxwalkError as e:
        _one_line(e)
        assert str(e).startswith("plan.json")
        return
    assert isinstance(plan, Plan)
    assert all(math.isfinite(v) for v in _numbers(dataclasses.replace(plan, extra={})))
    assert len(plan.steps) <= MAX_STEPS
    for s in plan.steps:
        assert 0 < s.single_support_s <= MAX_SINGLE_SUPPORT_S and s.double_support_s >= 0 and s.waist_height_m > 0
        assert s.swing_foot in ("left", "right") and s.arms in ("standard", "folded")
    assert sum(s.single_support_s + s.double_support_s for s in plan.steps) <= MAX_WALK_DURATION_S


@SETTINGS
@given(mutated(spec_dict()))
def test_walk_spec_checker(data):
    from voxwalk.walking.spec import _check_spec

    try:
        v = _check_spec(data, "spec.yaml")
    except VoxwalkError as e:
        _one_line(e)
        assert str(e).startswith("spec.yaml")
        return
    assert all(math.isfinite(x) for x in _numbers(v))
    assert sum(seg["n"] for seg in v["segments"]) + 1 <= MAX_STEPS
    assert 0 < v["ss"] <= MAX_SINGLE_SUPPORT_S


@dataclasses.dataclass(frozen=True)
class _Cfg:
    x_m: float = 1.0
    maybe_s: float | None = None
    pair: tuple[float, float] = (0.0, 1.0)
    n: int = 3
    name: str = "a"


@SETTINGS
@given(st.dictionaries(st.sampled_from(["x_m", "maybe_s", "pair", "n", "name", "other"]), values, max_size=4))
def test_config_reader(data):
    try:
        cfg = from_dict(_Cfg, data, source="c.yaml")
    except VoxwalkError as e:
        _one_line(e)
        assert str(e).startswith("c.yaml: ")
        return
    assert all(math.isfinite(v) for v in _numbers(cfg))
    assert isinstance(cfg.n, int) and isinstance(cfg.name, str) and len(cfg.pair) == 2


@SETTINGS
@given(st.binary(max_size=64))
def test_json_and_pfm_readers_on_any_bytes(tmp_path_factory, blob):
    from voxwalk.formats.atomic import read_json
    from voxwalk.formats.pfm import read_pfm

    d = tmp_path_factory.mktemp("blob")
    p = d / "x.json"
    p.write_bytes(blob)
    try:
        read_json(p)
    except VoxwalkError as e:
        _one_line(e)
    q = d / "x.pfm"
    q.write_bytes(b"Pf\n2 2\n-1\n" + blob if blob[:1] == b"+" else blob)
    try:
        a = read_pfm(q)
        assert a.dtype == np.float32 and a.ndim in (2, 3)
    except VoxwalkError as e:
        _one_line(e)


@pytest.mark.parametrize("text", ["Pf\n3 2\n-1\n", "PF\n1 1\n1e\n", "Pf\n99999999999 1\n-1\n", "Pf\n1 1\nnan\n"])
def test_pfm_headers(tmp_path, text):
    from voxwalk.formats.pfm import read_pfm

    p = tmp_path / "x.pfm"
    p.write_bytes(text.encode() + bytes(8))
    with pytest.raises(VoxwalkError):
        read_pfm(p)


@pytest.fixture(scope="module")
def dataset_files(tmp_path_factory):
    import json

    from .test_bad_inputs import make_dataset

    root = make_dataset(tmp_path_factory.mktemp("prop") / "ds")
    return root, {f: json.loads((root / f).read_text()) for f in ("dataset.json", "rig.json", "frames.json")}


@SETTINGS
@given(st.sampled_from(["dataset.json", "rig.json", "frames.json"]), st.data())
def test_dataset_reader(dataset_files, name, data):
    import json

    from voxwalk.formats.dataset import Dataset

    root, docs = dataset_files
    doc = data.draw(mutated(docs[name]))
    text = json.dumps(doc)
    original = (root / name).read_text()
    try:
        (root / name).write_text(text)
        try:
            ds = Dataset(root)
        except VoxwalkError as e:
            _one_line(e)
            assert str(e).startswith(str(root))
            return
        idx = [f["index"] for f in ds.frames]
        assert len(set(idx)) == len(idx) and all(isinstance(i, int) and i >= 0 for i in idx)
        for cam in ds.cameras:
            K = ds.K(cam)
            assert K.shape == (3, 3) and np.all(np.isfinite(K)) and K[0, 0] > 0 and K[1, 1] > 0
            w, h = ds.image_size(cam)
            assert w >= 1 and h >= 1
            for i in range(len(ds)):
                T = ds.world_from_cam(i, cam)
                assert T.shape == (4, 4) and np.all(np.isfinite(T))
    finally:
        (root / name).write_text(original)
