"""Command ``import-urdf``: the serial chain base -> tip of a URDF as a general-form robot file,
every body rigidly carried by a chain link lumped into it (:mod:`cobot_casadi.robot.urdf_import`).
The file is written atomically: nothing is written when the URDF cannot be used."""
from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

from ..robot.urdf_import import ImportedChain, c_identifier, chain_to_toml, import_urdf, robot_from_chain
from .common import UsageError, parse_locks

_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    folder = path.parent
    if not folder.is_dir():
        raise UsageError(f"-o: folder {str(folder)!r} does not exist")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 -> what open() would give
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise UsageError(f"-o: cannot write {str(path)!r}: {exc.strerror or exc}") from None


def _limits(j) -> str:
    if j.q_min is None:
        return "continuous"
    return f"[{j.q_min:g}, {j.q_max:g}] {'m' if j.type == 'prismatic' else 'rad'}"


def print_chain(chain: ImportedChain, name: str) -> None:
    print(f"{name}: {chain.n} moving joints {chain.root} -> {chain.tip}, moving mass {chain.total_mass:.6g} kg")
    for k, j in enumerate(chain.joints, start=1):
        axis = "[" + ", ".join(f"{a:g}" for a in j.axis) + "]"
        print(f"  {k:2d} {j.name:24s} {j.type:10s} axis {axis:18s} {_limits(j):28s} "
              f"{j.link} ({j.inertial[0]:.6g} kg)")
    print(f"lumped into chain links: {len(chain.lumped) or 'none'}")
    for s in chain.lumped:
        print(f"  {s}")
    print(f"dropped (fixed to the world): {len(chain.dropped) or 'none'}")
    for s in chain.dropped:
        print(f"  {s}")
    for s in chain.warnings:
        print(f"warning: {s}", file=sys.stderr)


def run_import_urdf(args) -> int:
    locks = parse_locks(args.lock)
    if args.name is not None and not _C_IDENTIFIER.match(args.name):
        raise UsageError(f"--name: expected a C identifier such as 'ur5', got {args.name!r}")
    chain = import_urdf(args.urdf, tip=args.tip, base=args.base, locks=locks)
    name = args.name or c_identifier(chain.robot_name)
    out = Path(args.out) if args.out else Path.cwd() / f"{name}.toml"
    text = chain_to_toml(chain, name, str(args.urdf), chain.sha256)
    robot_from_chain(chain, name)  # the robot file's own checks (bounds, inertia) before anything is written
    write_atomically(out, text)
    print_chain(chain, name)
    print(f"wrote {out}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("import-urdf", help="the chain base -> tip of a URDF as a robot file (carried bodies lumped)")
    p.add_argument("urdf", metavar="ROBOT.urdf", help="URDF file (xacro files: run xacro first)")
    p.add_argument("--base", metavar="LINK", help="first link of the chain (default: the URDF's root link)")
    p.add_argument("--tip", required=True, metavar="LINK", help="last link of the chain (the tool is its frame)")
    p.add_argument("-o", "--out", metavar="FILE", help="robot file to write (default: NAME.toml here)")
    p.add_argument("--name", help="robot name, a C identifier (default: the URDF's robot name made one)")
    p.add_argument("--lock", action="append", metavar="JOINT=VALUE",
                   help="hold JOINT at VALUE (rad or m; default 0 for every joint off the chain); repeatable")
    p.set_defaults(run=run_import_urdf)
