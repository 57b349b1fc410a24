"""The checkout's generator entry: ``python -m gen [--check]`` (see :mod:`cobot_casadi.codegen`)."""
