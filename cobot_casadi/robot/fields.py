"""Field checks shared by the robot file and the task file: each failure is one
:class:`~.errors.RobotFileError` line naming the file, the place (``joint 3``, ``[circle]``) and
the field."""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path

from .errors import RobotFileError


def read_toml(path: Path) -> tuple[dict, bytes]:
    """(the parsed table, the file's bytes) of a TOML file; RobotFileError in one line when it
    cannot be read or is not valid TOML."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        return tomllib.loads(raw.decode("utf-8")), raw
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RobotFileError(f"{path}: not valid TOML: {exc}") from None


def near(key: str, allowed) -> str:
    m = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    return f" (did you mean '{m[0]}'?)" if m else ""


class Context:
    """Builds the one-line error messages: '<file>: joint 3: field 'mass': ...'."""

    def __init__(self, path: str):
        self.path = path

    def fail(self, where: str, msg: str) -> RobotFileError:
        return RobotFileError(f"{self.path}: {where}: {msg}")


def check_keys(ctx: Context, where: str, table: dict, required, optional) -> None:
    allowed = tuple(required) + tuple(optional)
    for key in table:
        if key not in allowed:
            raise ctx.fail(where, f"unknown key '{key}'{near(key, allowed)}")
    for key in required:
        if key not in table:
            raise ctx.fail(where, f"missing key '{key}'")


def number(ctx: Context, where: str, field: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.fail(where, f"field '{field}': expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ctx.fail(where, f"field '{field}': must be finite, got {value!r}")
    return v


def vector(ctx: Context, where: str, field: str, value, length: int) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise ctx.fail(where, f"field '{field}': expected a list of {length} numbers, got {value!r}")
    if len(value) != length:
        raise ctx.fail(where, f"field '{field}': expected {length} numbers, got {len(value)}")
    return tuple(number(ctx, where, f"{field}[{k}]", x) for k, x in enumerate(value))
