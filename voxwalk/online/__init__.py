"""The online loop (``voxwalk run``): capture -> stereo -> map -> plan in memory, cycle by cycle."""
