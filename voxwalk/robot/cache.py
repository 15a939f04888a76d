"""Envelopes cached per robot: in memory and as JSON under ``$VOXWALK_CACHE/envelope``.

:func:`robot_envelope` is the one entry point: a robot name or YAML (computed from the URDF by
:func:`~voxwalk.robot.tabulate.compute_envelope`, or read as numbers for a ``kind: envelope``
YAML), or a :class:`RobotConfig`. The key covers the robot config, the envelope config, the URDF's
bytes and :data:`ENVELOPE_VERSION`; a cache file that cannot be read back is recomputed.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..config import load_yaml, to_dict
from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_json
from .config import RobotConfig, load_robot, robot_config_path
from .model import cache_root, resolve_urdf
from .numeric import envelope_from_numbers
from .tables import Envelope, EnvelopeConfig
from .tabulate import compute_envelope

ENVELOPE_VERSION = 7


def envelope_key(cfg: RobotConfig, env_cfg: EnvelopeConfig) -> str:
    """16 hex digits naming the envelope of ``cfg`` under ``env_cfg``."""
    urdf, _ = resolve_urdf(cfg)
    c = {k: v for k, v in to_dict(cfg).items() if k != "source"}
    blob = json.dumps([ENVELOPE_VERSION, c, to_dict(env_cfg), hashlib.sha1(urdf.read_bytes()).hexdigest()],
                      sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


class EnvelopeCache:
    """Envelopes by key: in memory, then in ``folder`` (default ``$VOXWALK_CACHE/envelope``)."""

    def __init__(self, folder: str | Path | None = None):
        self._folder = Path(folder) if folder is not None else None
        self._memo: dict[str, Envelope] = {}

    @property
    def folder(self) -> Path:
        d = self._folder if self._folder is not None else cache_root() / "envelope"
        d.mkdir(parents=True, exist_ok=True)
        return d

    def get(self, cfg: RobotConfig, env_cfg: EnvelopeConfig) -> Envelope:
        key = envelope_key(cfg, env_cfg)
        if key not in self._memo:
            path = self.folder / f"{cfg.name}-{key}.json"
            env = self._read(path)
            if env is None:
                env = compute_envelope(cfg, env_cfg)
                atomic_write_json(path, env.to_json())
            self._memo[key] = env
        return self._memo[key]

    @staticmethod
    def _read(path: Path) -> Envelope | None:
        """The envelope in ``path``; None if it is missing, stale or broken (then it is recomputed)."""
        if not path.is_file():
            return None
        try:
            return Envelope.from_json(json.loads(path.read_text()))
        except (OSError, ValueError, KeyError, TypeError, VoxwalkError):
            return None


ENVELOPES = EnvelopeCache()


def robot_envelope(robot: str | Path | RobotConfig, env_cfg: EnvelopeConfig = EnvelopeConfig(),
                   cache: EnvelopeCache = ENVELOPES) -> Envelope:
    """The envelope of a robot: ``talos`` (or a robot YAML, computed from the URDF and cached),
    a ``kind: envelope`` YAML of numbers (e.g. ``hrp2_envelope``), or a :class:`RobotConfig`."""
    if isinstance(robot, RobotConfig):
        return cache.get(robot, env_cfg)
    path = robot_config_path(robot)
    data = load_yaml(path)
    if data.get("kind") == "envelope":
        return envelope_from_numbers(path)
    return cache.get(load_robot(path), env_cfg)
