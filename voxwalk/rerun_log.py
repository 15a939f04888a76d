"""Rerun recordings (``.rrd``) of voxwalk runs, on one ``frame`` timeline (rerun-sdk).

Timelines: ``frame`` (``voxwalk map``: the dataset's frame index); ``view`` (the online loop's view
number) and ``time_s`` (``voxwalk run`` / ``walk``: simulated seconds of the walk; a view is stamped
at the walk's time when it was taken, or without a closed-loop walk at the planned time of the
steps executed before it).

Entity paths (world frame: x forward, y left, z up, metres)::

    world                          view coordinates RIGHT_HAND_Z_UP (static)
    world/camera/<cam>             Transform3D world_from_cam + Pinhole (K, size; OpenCV axes: RDF)
    world/camera/<cam>/image       the camera image (grey uint8)
    world/camera/<cam>/depth       DepthImage [m] (0 = no range)
    world/camera/<cam>/disparity   disparity [px] (float32, 0 = none), when the input has it
    world/map/occupied             Boxes3D: the occupied voxels (p >= p_thd) after each view's update
    world/map/bounds               Boxes3D: the grid's extent (static)
    world/plan/footsteps           Boxes3D: the soles of the plan made at a view, labelled with the
                                   step's posture (waist height, waist yaw, arms)
    world/steps                    Boxes3D: the executed (or walked) steps (static)
    world/robot/<geometry>         Transform3D of each collision body of the simulated robot
                                   (``ROBOT_LOG_HZ``) with its Mesh3D (static)
    world/walk/com, world/walk/zmp LineStrips3D: the measured CoM and ZMP paths (static)
    walk/com_m/{ref,meas}/{x,y,z}  Scalars: CoM reference / measured [m] on ``time_s``
    walk/zmp_m/{ref,meas}/{x,y}    Scalars: ZMP reference / measured [m] on ``time_s``

Open with ``rerun FILE.rrd`` (the viewer comes with ``pip install rerun-sdk``). Read back with
``rerun.chunk.RrdReader(FILE).stream().to_chunks()`` (rerun's own reader; see
``tests/mapping/test_rerun.py``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import VoxwalkError
from .formats.atomic import atomic_path

OCCUPIED_RGB = (220, 30, 30)  # the paper's colour for occupied voxels (voxwalk.mapping.export)
FOOT_RGB = {"left": (40, 120, 230), "right": (230, 150, 30)}  # sole colours (left blue, right orange)
ROBOT_RGB = (170, 170, 180)
COM_RGB, ZMP_RGB = (20, 180, 60), (200, 40, 200)
ROBOT_LOG_HZ = 25.0  # link poses and CoM/ZMP samples per simulated second in a recording
SOLE_THICKNESS_M = 0.01  # drawn height of a footstep box


def _rr():
    try:
        import rerun as rr
    except ImportError:  # pragma: no cover - a dependency of voxwalk
        raise VoxwalkError("--rerun needs the rerun-sdk package (pip install rerun-sdk)") from None
    return rr


def check_rerun_path(rerun_path: str | Path, out: Path, inputs) -> Path:
    """``--rerun FILE.rrd``: a file name ending in .rrd, not a folder, outside ``--out`` (that
    folder is replaced as a whole) and outside the inputs."""
    p = Path(rerun_path)
    if p.suffix != ".rrd":
        raise VoxwalkError(f"--rerun {p}: expected a file name ending in .rrd")
    if p.is_dir():
        raise VoxwalkError(f"--rerun {p}: is a folder; expected a file name ending in .rrd")
    r = Path(os.path.realpath(p))
    r_out = Path(os.path.realpath(out))
    if r_out in r.parents:
        raise VoxwalkError(f"--rerun {p}: inside --out {out}, which is replaced as a whole; "
                           f"write the recording beside it")
    for inp in inputs:
        if inp is not None:
            r_in = Path(os.path.realpath(inp))
            if r == r_in or r_in in r.parents:
                raise VoxwalkError(f"--rerun {p}: inside the input {inp}; write the recording outside it")
    return p


def geometry_mesh(g) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float32 [m], triangles (T, 3) int32) of a Pinocchio collision object in its
    own frame: its STL mesh (scaled), or its box / cylinder / sphere / capsule primitive."""
    import open3d as o3d

    from .robot.model import read_stl

    geo, kind = g.geometry, type(g.geometry).__name__
    if kind == "Box":
        sx, sy, sz = 2 * np.asarray(geo.halfSide, float)
        m = o3d.geometry.TriangleMesh.create_box(sx, sy, sz).translate((-sx / 2, -sy / 2, -sz / 2))
    elif kind in ("Cylinder", "Capsule"):
        r, h = float(geo.radius), 2 * float(geo.halfLength)
        m = o3d.geometry.TriangleMesh.create_cylinder(r, h)
        if kind == "Capsule":
            for z in (-h / 2, h / 2):
                m += o3d.geometry.TriangleMesh.create_sphere(r).translate((0, 0, z))
    elif kind == "Sphere":
        m = o3d.geometry.TriangleMesh.create_sphere(float(geo.radius))
    else:
        tris = read_stl(Path(g.meshPath)).reshape(-1, 3) * np.asarray(g.meshScale, np.float32)
        return tris.astype(np.float32), np.arange(len(tris), dtype=np.int32).reshape(-1, 3)
    return np.asarray(m.vertices, np.float32), np.asarray(m.triangles, np.int32)


class RerunLog:
    """A recording written to ``path`` (atomically: under a temporary name until :meth:`close`)."""

    def __init__(self, path: str | Path, application_id: str = "voxwalk"):
        rr = self._rr = _rr()
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise VoxwalkError(f"--rerun {self.path}: expected a file name ending in .rrd")
        self._atomic = atomic_path(self.path)
        self._tmp = self._atomic.__enter__()
        self.rec = rr.RecordingStream(application_id)
        self.rec.save(str(self._tmp))
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def set_frame(self, index: int) -> None:
        self.rec.set_time("frame", sequence=int(index))

    def set_view(self, view: int, time_s: float) -> None:
        """The online loop's timelines for what follows: view number and simulated seconds."""
        self.rec.set_time("view", sequence=int(view))
        self.rec.set_time("time_s", duration=float(time_s))

    def footsteps(self, entity: str, steps, foot_length_m: float, foot_width_m: float,
                  static: bool = False) -> None:
        """Soles of ``steps`` (:class:`voxwalk.formats.plan.Step`) as boxes labelled with the posture."""
        rr = self._rr
        steps = list(steps)
        if not steps:
            self.rec.log(entity, rr.Clear(recursive=False), static=static)
            return
        c = np.array([(s.foot.x_m, s.foot.y_m, SOLE_THICKNESS_M / 2) for s in steps], np.float32)
        half = np.tile(np.array([foot_length_m / 2, foot_width_m / 2, SOLE_THICKNESS_M / 2], np.float32),
                       (len(steps), 1))
        rot = [rr.RotationAxisAngle(axis=(0, 0, 1), radians=float(s.foot.yaw_rad)) for s in steps]
        labels = [f"#{s.index} {s.swing_foot}: waist {s.waist_height_m:.3f} m, yaw {s.torso_yaw_rad:+.2f} rad, "
                  f"arms {s.arms}" for s in steps]
        self.rec.log(entity, rr.Boxes3D(centers=c, half_sizes=half, rotation_axis_angles=rot, labels=labels,
                                        colors=[FOOT_RGB[s.swing_foot] for s in steps], show_labels=False),
                     static=static)

    def robot_meshes(self, model) -> list[str]:
        """The collision meshes of a :class:`voxwalk.robot.model.RobotModel` under
        ``world/robot/<geometry>`` (static, in each body's frame); returns the entity paths."""
        rr = self._rr
        paths = []
        for g in model.collision_model.geometryObjects:
            v, f = geometry_mesh(g)
            path = f"world/robot/{g.name}"
            self.rec.log(path, rr.Mesh3D(vertex_positions=v, triangle_indices=f, albedo_factor=ROBOT_RGB), static=True)
            paths.append(path)
        return paths

    def walk(self, arrays: dict, model) -> int:
        """A walk's log (``log.npz`` of :class:`voxwalk.walking.pipeline.WalkSession`) on the
        ``time_s`` timeline: the robot's collision bodies at ``ROBOT_LOG_HZ``, CoM and ZMP
        (reference and measured) as scalars and as 3-D paths; returns the samples logged."""
        import pinocchio as pin

        rr = self._rr
        t = np.asarray(arrays["t_s"], np.float64)
        if len(t) == 0:
            return 0
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        k = np.arange(0, len(t), max(1, int(round(1.0 / (ROBOT_LOG_HZ * dt)))))
        times = [rr.TimeColumn("time_s", duration=t[k])]
        geo = model.collision_model
        gdata = geo.createData()
        T = np.zeros((geo.ngeoms, len(k), 4, 4))
        for n, i in enumerate(k):
            q = np.zeros(model.model.nq)
            q[:3] = arrays["base_m"][i]
            q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*arrays["rpy_rad"][i])).coeffs()
            q[7:] = arrays["q_meas"][i]
            pin.forwardKinematics(model.model, model.data, q)
            pin.updateGeometryPlacements(model.model, model.data, geo, gdata)
            for g in range(geo.ngeoms):
                T[g, n] = gdata.oMg[g].homogeneous
        self.robot_meshes(model)
        for g, obj in enumerate(geo.geometryObjects):
            self.rec.send_columns(f"world/robot/{obj.name}", indexes=times,
                                  columns=rr.Transform3D.columns(translation=T[g, :, :3, 3], mat3x3=T[g, :, :3, :3]))
        series = {"com_m/ref": arrays["com_ref_m"], "com_m/meas": arrays["com_meas_m"],
                  "zmp_m/ref": arrays["zmp_ref_m"], "zmp_m/meas": arrays["zmp_meas_m"]}
        for name, v in series.items():
            v = np.asarray(v, np.float64)[k]
            for a, axis in enumerate("xyz"[:v.shape[1]]):
                self.rec.send_columns(f"walk/{name}/{axis}", indexes=times, columns=rr.Scalars.columns(scalars=v[:, a]))
        com = np.asarray(arrays["com_meas_m"], np.float32)[k]
        zmp = np.asarray(arrays["zmp_meas_m"], np.float32)[k]
        zmp = np.column_stack([zmp, np.zeros(len(zmp), np.float32)])[np.isfinite(zmp).all(axis=1)]
        self.rec.log("world/walk/com", rr.LineStrips3D([com], colors=[COM_RGB]), static=True)
        self.rec.log("world/walk/zmp", rr.LineStrips3D([zmp], colors=[ZMP_RGB]), static=True)
        return len(k)

    def camera(self, name: str, world_from_cam: np.ndarray, K: np.ndarray, size_wh: tuple[int, int],
               image: np.ndarray | None = None, depth_m: np.ndarray | None = None,
               disparity_px: np.ndarray | None = None) -> None:
        rr = self._rr
        T = np.asarray(world_from_cam, np.float64)
        base = f"world/camera/{name}"
        self.rec.log(base, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        self.rec.log(base, rr.Pinhole(image_from_camera=np.asarray(K, np.float64), resolution=list(size_wh),
                                      camera_xyz=rr.ViewCoordinates.RDF))
        if image is not None:
            self.rec.log(f"{base}/image", rr.Image(np.asarray(image)))
        if depth_m is not None:
            d = np.where(np.isfinite(depth_m), depth_m, 0.0).astype(np.float32)
            self.rec.log(f"{base}/depth", rr.DepthImage(d, meter=1.0))
        if disparity_px is not None:
            d = np.where(np.isfinite(disparity_px), disparity_px, 0.0).astype(np.float32)
            self.rec.log(f"{base}/disparity", rr.Image(d))

    def voxels(self, entity: str, centres_m: np.ndarray, size_m: float, rgb=OCCUPIED_RGB) -> None:
        rr = self._rr
        c = np.asarray(centres_m, np.float32).reshape(-1, 3)
        self.rec.log(entity, rr.Boxes3D(centers=c, half_sizes=np.full((len(c), 3), size_m / 2, np.float32),
                                        colors=np.tile(np.asarray(rgb, np.uint8), (len(c), 1)),
                                        fill_mode=rr.components.FillMode.Solid))

    def bounds(self, entity: str, lo_m, hi_m) -> None:
        rr = self._rr
        lo, hi = np.asarray(lo_m, np.float32), np.asarray(hi_m, np.float32)
        self.rec.log(entity, rr.Boxes3D(centers=[(lo + hi) / 2], half_sizes=[(hi - lo) / 2]), static=True)

    def close(self, ok: bool = True) -> Path:
        """Flush and move the file under its name (``ok``), or drop it (an error happened)."""
        self.rec.flush()
        self.rec.disconnect()
        if ok:
            self._atomic.__exit__(None, None, None)
        else:
            self._atomic.__exit__(VoxwalkError, VoxwalkError("aborted"), None)
        return self.path


def log_gridmap(log: RerunLog, gm, entity: str = "world/map/occupied") -> int:
    """The occupied voxels of a :class:`voxwalk.mapping.grid.GridMap` as boxes; returns their number."""
    idx = np.argwhere(gm.occupied())
    log.voxels(entity, np.asarray(gm.spec.origin_m) + gm.spec.resolution_m * idx, gm.spec.resolution_m)
    return len(idx)


def log_walk_npz(log: RerunLog, log_npz: str | Path, robot_cfg) -> int:
    """:meth:`RerunLog.walk` of a walk's ``log.npz`` for the robot of ``robot_cfg``; returns the samples."""
    from .robot.model import RobotModel

    with np.load(log_npz) as z:
        return log.walk({k: z[k] for k in z.files}, RobotModel(robot_cfg))


__all__ = ["RerunLog", "check_rerun_path", "log_gridmap", "log_walk_npz"]
