"""``python -m cobot_casadi``: the same as the ``cobot-casadi`` command."""
import sys

from .cli.main import main

sys.exit(main())
