"""Layer 2, symbolic: the CasADi SX builders, one pure function per generated Function (robot in,
``casadi.Function`` out): kinematics (eqs. 1-10), dynamics (eqs. 20-23), the IK steps (eqs.
11-19, 25) and their registry (:mod:`.registry`), which the generator, the loader and the tests read."""
