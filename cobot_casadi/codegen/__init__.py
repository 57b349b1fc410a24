"""Layer 3, codegen: the only place C is written. :mod:`.emit` turns the registry's Functions into
one C file per function and an index header, :mod:`.trig` supplies the files' own sin/cos, and
:mod:`.main` is ``python -m gen``."""
from .emit import robot_files, write_robot

__all__ = ["robot_files", "write_robot"]
