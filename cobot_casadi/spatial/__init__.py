"""Layer −1, spatial: exact rotation helpers (:mod:`.rotations`) and rigid-body composition
(:mod:`.inertia`) in NumPy. The bottom layer: imports nothing of the package, so that the robot
layer (the robot file, the URDF import) can use them."""
