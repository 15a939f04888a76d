"""Locomotion planning (paper IV-B): movable space from the grid map, the step planner of waist
height / step length / walking width / upper-body posture, and view-direction control."""
