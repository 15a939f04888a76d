"""Simulated trinocular capture: PyBullet scenes -> voxwalk dataset folders (paper III-A)."""
