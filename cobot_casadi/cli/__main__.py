"""``python -m cobot_casadi.cli``: the same as the ``cobot-casadi`` command."""
import sys

from .main import main

sys.exit(main())
