"""Layer 0, spatial: plain NumPy rigid-body math the robot model is built with: rotations (named by
angle order), exact constant transforms, axis alignment (:mod:`.rotations`) and rigid-body
composition (:mod:`.inertia`). Imports nothing of the package."""
