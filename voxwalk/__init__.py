"""voxwalk: stereo range data -> 3D grid map -> step plan -> ZMP walking (Kanehiro et al.)."""

__version__ = "0.1.0"
