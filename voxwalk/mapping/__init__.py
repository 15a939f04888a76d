"""3D grid map generation and probabilistic accumulation (paper III-C, III-D)."""
