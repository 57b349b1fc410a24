"""Where the shipped robot files, their task files and their committed generated C live.

In an installed wheel they are package data under ``cobot_casadi/_shipped/`` (``robots/``,
``robots/tasks/``, ``generated/``); in a checkout (also an editable install) they are the
repository's own ``robots/`` and ``generated/`` folders. Everything else finds them through this
module, so that both work the same.

>>> sorted(p.stem for p in shipped_robots())
['cobot7', 'cobot7_heavy', 'panda']
>>> resolve_robot_path("panda").name
'panda.toml'
"""
from __future__ import annotations

from pathlib import Path

from .errors import RobotFileError

_PACKAGE = Path(__file__).resolve().parent.parent
_INSTALLED = _PACKAGE / "_shipped"  # the wheel's package data
_CHECKOUT = _PACKAGE.parent  # the repository, when running from a checkout


def data_root() -> Path:
    """The folder holding ``robots/`` and ``generated/``: the wheel's package data, else the checkout."""
    return _INSTALLED if (_INSTALLED / "robots").is_dir() else _CHECKOUT


ROBOTS_DIR = data_root() / "robots"
TASKS_DIR = ROBOTS_DIR / "tasks"
GENERATED_DIR = data_root() / "generated"


def shipped_robots() -> list[Path]:
    """The shipped robot files, sorted by name."""
    return sorted(ROBOTS_DIR.glob("*.toml"))


def shipped_names() -> list[str]:
    return [p.stem for p in shipped_robots()]


def resolve_robot_path(arg: str | Path) -> Path:
    """`arg` as a path when that file exists, else the shipped robot of that name (``"cobot7"``);
    RobotFileError naming both when it is neither."""
    path = Path(arg)
    if path.exists() or path.suffix:
        return path
    shipped = ROBOTS_DIR / f"{path.name}.toml"
    if shipped.is_file() and path.name == str(arg):
        return shipped
    raise RobotFileError(f"{arg}: no such robot file, and not a shipped robot (shipped: {', '.join(shipped_names())})")


def is_shipped(path: str | Path) -> bool:
    """True when `path` is one of the shipped robot files (not a user's copy of one)."""
    try:
        return Path(path).resolve().parent == ROBOTS_DIR.resolve()
    except OSError:
        return False


def shipped_task_path(robot_source: str | Path) -> Path | None:
    """The shipped task file of a shipped robot file (``robots/tasks/<robot>.toml``), else None."""
    if not is_shipped(robot_source):
        return None
    task = TASKS_DIR / f"{Path(robot_source).stem}.toml"
    return task if task.is_file() else None


def checkout_root() -> Path | None:
    """The repository this package runs from, or None for an installed wheel: the benchmarks
    (``bench/``) and the C harness (``c_harness/``) live only there."""
    if (_CHECKOUT / "c_harness").is_dir() and (_CHECKOUT / "pyproject.toml").is_file():
        return _CHECKOUT
    return None


def label(path: str | Path) -> str:
    """A robot file as named in generated banners: ``robots/<file>`` for shipped ones, else its file name."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(data_root().resolve()))
    except ValueError:
        return p.name
