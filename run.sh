#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine (Python 3.11): installs what the job needs, then runs it.
#   bash run.sh        the main job: regenerate generated/, evaluate and validate the paper's robot,
#                      then its IK on the circle (Fig. 4) and computed-torque tracking on the line (Fig. 5)
#   bash run.sh test   the whole test suite (what CI runs), one pytest worker per core (pytest-xdist)
#   bash run.sh bench  every figure of BENCHMARKS.md, re-measured: python -m bench --all (hours on a small machine)
set -euo pipefail
cd "$(dirname "$0")"
what="${1:-main}"

# --- Debian packages: only what the chosen job uses ---
#   gcc                     compiles the generated C that every command calls (main and test)
# test only:
#   make cmake valgrind     c_harness builds, the CMake consumer tests, callgrind instruction counts
#   gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
#                           the Cortex-M4F build of c_harness and its run under QEMU
#   liburdfdom-tools        check_urdf, the URDF parser ROS uses, on the exported URDF
#   python3-rosmaster ... rosout, iproute2
#                           ROS 1 from Debian's archive for the URDF/bag round trip (in a private network)
#   chromium                headless Chromium (WebGL on its bundled SwiftShader) for the run viewer's browser
#                           tests (tests/test_ros2_outputs.py; skipped without it) and `view --screenshot`
# bench only:
#   g++ valgrind            the Pinocchio C++ harness and the peers' generators, callgrind instruction counts
MAIN_APT=(gcc)
TEST_APT=(make cmake valgrind
  gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
  liburdfdom-tools
  python3-rosmaster python3-rospy python3-rosbag ros-robot-state-publisher python3-tf2-msgs
  python3-sensor-msgs python3-trajectory-msgs python3-roslaunch python3-rosparam python3-rostopic rosout
  iproute2
  chromium)
case "$what" in
  main) APT_PACKAGES=("${MAIN_APT[@]}"); EXTRAS="reference" ;;
  test) APT_PACKAGES=("${MAIN_APT[@]}" "${TEST_APT[@]}"); EXTRAS="test" ;;
  bench) APT_PACKAGES=("${MAIN_APT[@]}" g++ valgrind); EXTRAS="bench" ;;
  *) echo "usage: bash run.sh [main|test|bench]" >&2; exit 2 ;;
esac
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "installing Debian packages: ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# --- Python packages, in a venv of the project's own (editable: the checkout is the package) ---
#   main: cobot-casadi with casadi (pinned), numpy, matplotlib, rosbags, and PyPI `pin` (Pinocchio) for validate
#   test: the same plus pytest, pytest-xdist, sympy, example-robot-data, import-linter, mcap and mcap-ros2-support
#   bench: pin, example-robot-data and the peers of python -m bench --peers: adam-robotics[casadi],
#          cmeel-cppad, cmeel-cppadcodegen
PY=.venv/bin/python
if [ ! -x "$PY" ]; then
  python3 -m venv .venv
fi
stamp=.venv/.installed-$EXTRAS-$(sha256sum pyproject.toml | cut -c1-16)
if [ ! -f "$stamp" ]; then
  "$PY" -m pip install -q --upgrade pip
  "$PY" -m pip install -q -e ".[$EXTRAS]"
  touch "$stamp"
fi
export MPLBACKEND=Agg

case "$what" in
  main)
    "$PY" -m gen
    .venv/bin/cobot-casadi eval cobot7 --q 0.3,2.2,-0.4,2.0,0.5,1.9,-0.6 --qd 0.2,-0.1,0.3,0.1,-0.2,0.4,0.1 --qdd 0.5,0.1,-0.2,0.3,0.1,-0.4,0.2
    .venv/bin/cobot-casadi validate cobot7
    .venv/bin/cobot-casadi ik cobot7 --path circle --out out/ik-circle          # Fig. 4
    .venv/bin/cobot-casadi control cobot7 --path line --out out/control-line   # Fig. 5
    echo "figures and data in out/ik-circle and out/control-line" >&2
    ;;
  test)
    "$PY" -m gen --check
    # -n auto: one worker per core; --dist loadgroup: the tests sharing a costly module fixture (a
    # build folder, a venv, a simulated run; tests/conftest.py's XDIST_SHARED_FIXTURES) on one
    # worker, every other test wherever a worker is free (-n 0: all in one process, as before).
    "$PY" -m pytest -q -n auto --dist loadgroup
    ;;
  bench)
    "$PY" -m bench --all      # writes bench/results*.json, bench/scaling.json, docs/img/scaling.png, BENCHMARKS.md's tables
    ;;
esac
