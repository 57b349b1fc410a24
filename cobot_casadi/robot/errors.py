"""The error a robot or task file raises when it cannot be used."""
from __future__ import annotations


class RobotFileError(ValueError):
    """A robot or task file that cannot be used; str() is one line naming file, joint and field."""
