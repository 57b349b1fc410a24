"""Layer 1, numeric: plain NumPy on the robot model, no CasADi: the rotation and pose helpers
(:mod:`.rotations`) and the independent NumPy oracle of kinematics and dynamics (:mod:`.reference`)."""
