"""Locate a robot's URDF and meshes, and load it into Pinocchio (kinematics) or hand a
PyBullet-ready URDF to ``sim/``.

URDFs written ``PACKAGE://path`` are resolved inside an installed distribution's share folder
(``example-robot-data`` installs under ``site-packages/cmeel.prefix/share/``), never fetched.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ConfigError, VoxwalkError
from .config import RobotConfig


@functools.lru_cache(maxsize=None)
def share_dir(package: str) -> Path:
    """The ``share/<package>`` folder of an installed pip distribution (cmeel layout)."""
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(f"robot URDF needs the pip package {package!r}, which is not installed") from None
    for f in dist.files or []:
        parts = Path(f).parts
        if "share" in parts:
            i = parts.index("share")
            if i + 1 < len(parts) and parts[i + 1] == package:
                return Path(dist.locate_file(Path(*parts[: i + 2]))).resolve()
    raise ConfigError(f"pip package {package!r} has no share/{package} folder")


def resolve_urdf(cfg: RobotConfig) -> tuple[Path, list[Path]]:
    """(URDF path, package dirs for ``package://`` mesh references)."""
    m = re.match(r"^([A-Za-z0-9_.\-]+)://(.+)$", cfg.urdf)
    if m:
        share = share_dir(m.group(1))
        path = share / m.group(2)
        pkg_dirs = [share.parent]
    else:
        path = Path(cfg.urdf)
        if not path.is_absolute() and cfg.source:
            path = Path(cfg.source).parent / path
        pkg_dirs = [path.parent]
    if not path.is_file():
        raise ConfigError(f"{cfg.source or cfg.name}: urdf: no such file {path}")
    return path, pkg_dirs


def cache_root() -> Path:
    """``$VOXWALK_CACHE``, default ``<tmp>/voxwalk-cache``: derived files (URDF copies, meshes, envelopes)."""
    return Path(os.environ.get("VOXWALK_CACHE", Path(tempfile.gettempdir()) / "voxwalk-cache"))


def _write_cached(dst: Path, data: bytes) -> Path:
    if not dst.exists():
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_suffix(f".tmp{os.getpid()}")
        tmp.write_bytes(data)
        os.replace(tmp, dst)
    return dst


_STL_TRI = np.dtype([("normal", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])


def read_stl(path: Path) -> np.ndarray:
    """(T, 3, 3) float32 triangles of a binary or ASCII STL file."""
    data = path.read_bytes()
    if len(data) >= 84:
        n = int(np.frombuffer(data[80:84], "<u4")[0])
        if 84 + 50 * n == len(data):
            return np.frombuffer(data[84:], _STL_TRI, count=n)["v"].copy()
    if data.lstrip()[:5].lower() == b"solid":
        v = re.findall(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
        if v and len(v) % 3 == 0:
            return np.asarray(v, dtype=np.float32).reshape(-1, 3, 3)
    raise ConfigError(f"{path}: not a readable STL mesh")


def stl_bytes(tris: np.ndarray) -> bytes:
    """Binary STL of (T, 3, 3) triangles (normals from the winding)."""
    t = np.asarray(tris, dtype=np.float32)
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    rec = np.zeros(len(t), _STL_TRI)
    rec["normal"], rec["v"] = n, t
    return b"voxwalk mirrored mesh".ljust(80, b" ") + np.uint32(len(t)).tobytes() + rec.tobytes()


def _mirrored_mesh(path: Path, signs: np.ndarray) -> Path:
    """A copy of an STL mesh scaled by ``signs`` (+-1 per axis) with the triangle winding
    flipped when the scale mirrors, so that renderers keep drawing the outer faces."""
    tris = read_stl(path) * signs.astype(np.float32)
    if np.prod(signs) < 0:
        tris = tris[:, [0, 2, 1]]
    key = hashlib.sha1(path.read_bytes() + signs.tobytes()).hexdigest()[:12]
    return _write_cached(cache_root() / "meshes" / f"{path.stem}-{key}.stl", stl_bytes(tris))


def pybullet_urdf(cfg: RobotConfig) -> Path:
    """A copy of the URDF for PyBullet, cached under the system temp folder by content hash:
    ``package://`` mesh paths made absolute (PyBullet cannot resolve them), and meshes with a
    mirroring (negative) scale replaced by mirrored copies at positive scale (PyBullet's renderer
    would otherwise draw their inner faces: depth several cm too far on Talos's right limbs)."""
    path, pkg_dirs = resolve_urdf(cfg)
    text = path.read_text()

    def locate(rel: str) -> Path:
        for d in pkg_dirs:
            cand = d / rel
            if cand.exists():
                return cand
        raise ConfigError(f"{path}: mesh package://{rel} not found under {', '.join(map(str, pkg_dirs))}")

    def sub_mesh(m: re.Match) -> str:
        rel, scale = m.group(1), m.group(2)
        mesh = locate(rel)
        if scale is not None:
            try:
                sc = np.array([float(v) for v in scale.split()])
            except ValueError:  # e.g. a xacro leftover "${reflect*1}" inside a comment: keep as is
                sc = np.ones(0)
            if len(sc) == 3 and np.any(sc < 0) and mesh.suffix.lower() == ".stl":
                mesh = _mirrored_mesh(mesh, np.sign(sc))
                scale = " ".join(repr(float(abs(v))) for v in sc)
        return f'<mesh filename="{mesh}"' + (f' scale="{scale}"' if scale is not None else "")

    out = re.sub(r'<mesh\s+filename="package://([^"]+)"(?:\s+scale="([^"]+)")?', sub_mesh, text)
    out = re.sub(r'filename="package://([^"]+)"', lambda m: f'filename="{locate(m.group(1))}"', out)
    digest = hashlib.sha1(out.encode()).hexdigest()[:12]
    return _write_cached(cache_root() / "urdf" / f"{path.stem}-{digest}.urdf", out.encode())


@functools.lru_cache(maxsize=8)
def _parse_urdf(urdf: str, pkg_dirs: tuple[str, ...]):
    """(Pinocchio model, collision model) of a URDF, parsed once per process. Both are read-only
    descriptions: every :class:`RobotModel` makes its own ``Data`` from them."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    try:
        collision = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.COLLISION, package_dirs=list(pkg_dirs))
    except (RuntimeError, ValueError, OSError) as e:  # meshes missing or unreadable
        raise ConfigError(f"{urdf}: cannot load collision meshes ({e})") from None
    return model, collision


class RobotModel:
    """Pinocchio model of a robot with a free-flyer base, plus name-based helpers. The parsed
    model is shared between instances (it is never modified); each instance owns its ``data``."""

    def __init__(self, cfg: RobotConfig):
        self.cfg = cfg
        urdf, pkg_dirs = resolve_urdf(cfg)
        self.urdf_path = urdf
        self.model, self.collision_model = _parse_urdf(str(urdf), tuple(str(d) for d in pkg_dirs))
        self.data = self.model.createData()
        missing = [j for j in cfg.joints.all_joints() if not self.model.existJointName(j)]
        if missing:
            raise ConfigError(
                f"{cfg.source or cfg.name}: joints: {missing[0]!r} is not a joint of {urdf.name}"
                f" ({len(missing)} missing roles)")
        for frame in (cfg.left_sole_frame, cfg.right_sole_frame, cfg.rig.parent_link, cfg.base_link):
            if not self.model.existFrame(frame):
                raise ConfigError(f"{cfg.source or cfg.name}: frame {frame!r} is not in {urdf.name}")
        for table in ("standard_posture", "folded_arms"):
            for j in getattr(cfg, table):
                if not self.model.existJointName(j):
                    raise ConfigError(f"{cfg.source or cfg.name}: {table}.{j}: not a joint of {urdf.name}")

    # --- configuration vectors -------------------------------------------------------------
    def idx_q(self, joint: str) -> int:
        return self.model.joints[self.model.getJointId(joint)].idx_q

    def idx_v(self, joint: str) -> int:
        return self.model.joints[self.model.getJointId(joint)].idx_v

    def neutral(self) -> np.ndarray:
        import pinocchio as pin

        return pin.neutral(self.model)

    def set_joints(self, q: np.ndarray, angles: dict[str, float]) -> np.ndarray:
        q = np.array(q, dtype=np.float64)
        for j, a in angles.items():
            q[self.idx_q(j)] = a
        return q

    def standard_q(self, extra: dict[str, float] | None = None) -> np.ndarray:
        """Standard posture with the base placed so that the lower sole touches z = 0 and the
        feet are centred on the origin."""
        q = self.set_joints(self.neutral(), dict(self.cfg.standard_posture))
        if extra:
            q = self.set_joints(q, extra)
        return self.place_on_floor(q)

    def place_on_floor(self, q: np.ndarray) -> np.ndarray:
        q = np.array(q)
        q[:3] = 0.0
        q[3:7] = [0, 0, 0, 1]
        lf, rf = self.frame_pose(q, self.cfg.left_sole_frame), self.frame_pose(q, self.cfg.right_sole_frame)
        mid = 0.5 * (lf[:3, 3] + rf[:3, 3])
        q[0] -= mid[0]
        q[1] -= mid[1]
        q[2] -= min(lf[2, 3], rf[2, 3])
        return q

    # --- kinematics -------------------------------------------------------------------------
    def frame_pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        """``world_from_frame`` (4x4) at configuration ``q``."""
        import pinocchio as pin

        pin.forwardKinematics(self.model, self.data, q)
        fid = self.model.getFrameId(frame)
        pin.updateFramePlacement(self.model, self.data, fid)
        return np.asarray(self.data.oMf[fid].homogeneous).copy()

    def com(self, q: np.ndarray) -> np.ndarray:
        import pinocchio as pin

        return np.asarray(pin.centerOfMass(self.model, self.data, q)).copy()

    def world_from_rig(self, q: np.ndarray) -> np.ndarray:
        return self.frame_pose(q, self.cfg.rig.parent_link) @ self.cfg.rig.parent_from_rig()

    @property
    def mass_kg(self) -> float:
        import pinocchio as pin

        return float(pin.computeTotalMass(self.model))


def load_model(cfg: RobotConfig) -> RobotModel:
    """The Pinocchio model of ``cfg``: the URDF is parsed once per process, the returned object
    (and its ``data``) belongs to the caller."""
    return RobotModel(cfg)


def check_joint_roles(cfg: RobotConfig) -> None:
    """Raise a clear error if the robot lacks a joint role the planner or walker needs."""
    load_model(cfg)
