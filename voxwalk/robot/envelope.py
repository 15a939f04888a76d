"""The robot's posture envelope: its height and width for a walking posture, from the model.

One import for the planner and the online loop; the concepts live in their own modules:

* :mod:`voxwalk.robot.kinematics` -- leg IK, joint limits, reach, knee torque (shared with the walker),
* :mod:`voxwalk.robot.posture` -- :class:`Posture`, :class:`PostureModel` (pose the robot, measure
  its :class:`Bounds`),
* :mod:`voxwalk.robot.tables` -- :class:`Envelope` (the tables the planner reads),
  :class:`EnvelopeConfig`, :func:`narrowing_path`,
* :mod:`voxwalk.robot.tabulate` -- :func:`compute_envelope` from the URDF,
* :mod:`voxwalk.robot.numeric` -- :class:`NumericEnvelope` and :func:`envelope_from_numbers`
  (robots without a URDF here, e.g. HRP-2),
* :mod:`voxwalk.robot.cache` -- :func:`robot_envelope`, cached per robot in memory and on disk.
"""

from __future__ import annotations

from .cache import ENVELOPE_VERSION, ENVELOPES, EnvelopeCache, envelope_key, robot_envelope
from .numeric import NumericEnvelope, NumericWidthPosture, envelope_from_numbers
from .posture import Bounds, Posture, PostureModel, local_points
from .tables import ARMS, Envelope, EnvelopeConfig, WidthPosture, narrowing_path
from .tabulate import compute_envelope, lowest_waist_height, width_postures

__all__ = ["ARMS", "Bounds", "ENVELOPES", "ENVELOPE_VERSION", "Envelope", "EnvelopeCache", "EnvelopeConfig",
           "NumericEnvelope", "NumericWidthPosture", "Posture", "PostureModel", "WidthPosture", "compute_envelope",
           "envelope_from_numbers", "envelope_key", "local_points", "lowest_waist_height", "narrowing_path",
           "robot_envelope", "width_postures"]
