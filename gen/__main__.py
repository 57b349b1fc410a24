"""``python -m gen [--check] [ROBOT.toml ...]``: regenerate (or check) the checkout's ``generated/``.

A thin shim over :mod:`cobot_casadi.codegen.main`, run from the repository root; it is not part
of the installed package (``cobot-casadi generate ROBOT --out DIR`` is the installed equivalent)."""
from __future__ import annotations

import sys

from cobot_casadi.codegen.main import main

if __name__ == "__main__":
    sys.exit(main())
