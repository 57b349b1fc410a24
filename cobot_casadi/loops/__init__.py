"""Layer 6, loops: the fixed-step loops through the compiled C: the section-4 paths (eq. 26,
:mod:`.paths`), the IK loop of eq. (18) (:mod:`.ik_loop`) and computed-torque tracking of a
simulated plant (eqs. 24-25, :mod:`.control`)."""
