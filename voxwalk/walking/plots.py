"""Walking outputs: CoM/ZMP plots (Fig. 9 style), snapshot strip (Fig. 10 style), MP4 video.

Rendering uses PyBullet's ``ER_TINY_RENDERER`` (CPU, no display); only :class:`Recorder`
touches the simulator. Plot functions take the ``log.npz`` arrays.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..formats.atomic import atomic_path, atomic_write_image


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_com_zmp(log: dict, path: str | Path, title: str = "") -> Path:
    """CoM and ZMP (reference, measured) vs time along x and y, plus body roll/pitch."""
    plt = _plt()
    t = log["t_s"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, name in enumerate(("x", "y")):
        a = ax[i]
        a.plot(t, log["zmp_ref_m"][:, i], "k--", lw=0.8, label="ZMP reference")
        a.plot(t, log["zmp_meas_m"][:, i], color="tab:orange", lw=0.5, alpha=0.7, label="ZMP measured")
        a.plot(t, log["com_ref_m"][:, i], "b-", lw=1.2, label="CoM pattern")
        a.plot(t, log["com_meas_m"][:, i], "g-", lw=1.0, label="CoM measured")
        a.set_ylabel(f"{name} [m]")
        a.grid(alpha=0.3)
    ax[0].legend(loc="upper left", fontsize=7, ncol=4)
    rpy = np.degrees(log["rpy_rad"])
    ax[2].plot(t, rpy[:, 0], label="roll")
    ax[2].plot(t, rpy[:, 1], label="pitch")
    ax[2].set_ylabel("body [deg]")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(fontsize=7)
    ax[2].grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return Path(path)


def plot_compensation(logs: dict[str, dict], path: str | Path, arm_start_s: float | None = None) -> Path:
    """Fig. 9: c_err, body roll and pitch vs time for runs with and without compensation."""
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name, log in logs.items():
        t = log["t_s"]
        if name == next(iter(logs)):
            ax[0].plot(t, log["c_err_m"][:, 0] * 100, label="c_err x")
            ax[0].plot(t, log["c_err_m"][:, 1] * 100, label="c_err y")
        ax[1].plot(t, np.degrees(log["rpy_rad"][:, 0]), label=name)
        ax[2].plot(t, np.degrees(log["rpy_rad"][:, 1]), label=name)
    ax[0].set_ylabel("CoM deviation [cm]")
    ax[1].set_ylabel("roll [deg]")
    ax[2].set_ylabel("pitch [deg]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
        if arm_start_s is not None:
            a.axvline(arm_start_s, color="k", lw=0.5, ls=":")
    fig.tight_layout()
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return Path(path)


class CaptureSchedule:
    """When the walk's video frames (every 1/fps of simulated time) and snapshots (every
    ``snapshot_every_s``) fall: :meth:`due` says which of the two are due at ``t_s``."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.next_frame = 0.0
        self.next_snap = 0.0

    def due(self, t_s: float, force: bool = False) -> tuple[bool, bool]:
        frame = bool(self.cfg.video) and (t_s >= self.next_frame or force)
        if frame:
            self.next_frame += 1.0 / self.cfg.video_fps
        snap = self.cfg.snapshot_every_s > 0 and (t_s >= self.next_snap or force)
        if snap:
            self.next_snap += self.cfg.snapshot_every_s
        return frame, snap


class Recorder:
    """Video frames every 1/fps of simulated time and a snapshot strip every few seconds, rendered
    from the simulator's client ``cid`` as it is now (the robot ``body`` in view)."""

    def __init__(self, cid: int, body: int, cfg, out_dir: Path):
        self.cid, self.body, self.cfg, self.out = cid, body, cfg, Path(out_dir)
        self.frames: list[np.ndarray] = []
        self.snaps: list[tuple[float, np.ndarray]] = []
        self.schedule = CaptureSchedule(cfg)

    def _render(self, target, w: int, h: int) -> np.ndarray:
        import pybullet as pb

        view = pb.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=[float(target[0]), float(target[1]), 0.8],
                                                    distance=3.2, yaw=50, pitch=-12, roll=0, upAxisIndex=2,
                                                    physicsClientId=self.cid)
        proj = pb.computeProjectionMatrixFOV(fov=45, aspect=w / h, nearVal=0.1, farVal=20, physicsClientId=self.cid)
        img = pb.getCameraImage(w, h, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.cid)
        return np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))[:, :, :3].copy()

    def capture(self, t_s: float, base_xyz, frame: bool, snap: bool) -> None:
        if frame:
            self.frames.append(self._render(base_xyz, *self.cfg.video_size_px))
        if snap:
            self.snaps.append((t_s, self._render(base_xyz, 240, 320)))

    def maybe_capture(self, t_s: float, q, force: bool = False) -> None:
        """Capture what is due at ``t_s`` (``q``: the robot's configuration, its base at ``q[:3]``)."""
        frame, snap = self.schedule.due(t_s, force)
        self.capture(t_s, np.asarray(q)[:3], frame, snap)

    def finish(self) -> dict:
        out = {}
        self.out.mkdir(parents=True, exist_ok=True)
        if self.snaps:
            import cv2

            tiles = []
            for t, im in self.snaps:
                im = np.ascontiguousarray(im)
                cv2.putText(im, f"t = {t:.1f} s", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
                tiles.append(im)
            strip = np.concatenate(tiles, axis=1)
            atomic_write_image(self.out / "snapshots.png", strip)
            out["snapshots"] = "snapshots.png"
            out["snapshot_times_s"] = [round(t, 3) for t, _ in self.snaps]
        if self.cfg.video and self.frames:
            import imageio.v2 as imageio

            with atomic_path(self.out / "video.mp4", ".mp4") as tmp:
                with imageio.get_writer(str(tmp), fps=self.cfg.video_fps, codec="libx264", quality=6,
                                        macro_block_size=8) as wr:
                    for f in self.frames:
                        wr.append_data(f)
            out["video"] = "video.mp4"
        return out
