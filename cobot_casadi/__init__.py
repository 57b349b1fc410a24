"""cobot-casadi: exact kinematics and dynamics of serial robot arms, built in CasADi SX and emitted as
dependency-free C.

The package is layered; each layer imports only the layers below it (an import-linter contract in
``pyproject.toml`` and a test enforce it):

``spatial`` → ``robot`` → ``numeric`` → ``symbolic`` → ``codegen`` → ``runtime`` → ``ik`` → ``loops`` →
``analysis`` → ``integrations`` → ``cli``.
"""
__version__ = "0.2.0"
