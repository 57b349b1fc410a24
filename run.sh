#!/usr/bin/env bash
# One entry point for a fresh Debian machine (Python 3.11, gcc): installs what the project needs,
# then runs the main job (default) or the tests.
#   bash run.sh        install, regenerate generated/, evaluate and validate the paper's robot
#   bash run.sh test   install, then the whole test suite (what CI runs)
set -euo pipefail
cd "$(dirname "$0")"
what="${1:-main}"

# --- system packages (Debian): compiler and valgrind for the C checks and benchmarks ---
need=()
command -v gcc >/dev/null || need+=(gcc)
command -v make >/dev/null || need+=(make)
command -v valgrind >/dev/null || need+=(valgrind)
if [ ${#need[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y --no-install-recommends "${need[@]}"
fi

# --- Python packages, in a venv of the project's own ---
PY=.venv/bin/python
if [ ! -x "$PY" ]; then
  python3 -m venv .venv
fi
stamp=.venv/.installed-$(sha256sum pyproject.toml | cut -c1-16)
if [ ! -f "$stamp" ]; then
  "$PY" -m pip install -q --upgrade pip
  "$PY" -m pip install -q -e ".[test]"
  touch "$stamp"
fi
export MPLBACKEND=Agg

case "$what" in
  main)
    "$PY" -m gen
    .venv/bin/cobot-casadi eval robots/cobot7.toml --q 0.3,2.2,-0.4,2.0,0.5,1.9,-0.6 --qd 0.2,-0.1,0.3,0.1,-0.2,0.4,0.1 --qdd 0.5,0.1,-0.2,0.3,0.1,-0.4,0.2
    .venv/bin/cobot-casadi validate robots/cobot7.toml
    ;;
  test)
    "$PY" -m gen --check
    "$PY" -m pytest -q
    ;;
  *)
    echo "usage: bash run.sh [main|test]" >&2
    exit 2
    ;;
esac
