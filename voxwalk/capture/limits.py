"""Bounds on the work of ``voxwalk capture`` (shared by its command and config)."""

MAX_CAPTURE_FRAMES = 100_000  # = voxwalk.formats.dataset.MAX_FRAMES
