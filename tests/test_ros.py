"""Trajectory export (bag + YAML, no ROS needed) and the real ROS 1 round trip: Debian's rosmaster,
robot_state_publisher and rosbag play, our URDF and bags, /tf compared with our FK on every sample."""
from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest

from cobot_casadi.integrations.ros_bags import START_STAMP, export_trajectory, stamp_ns, thin, yaml_float
from cobot_casadi.integrations.ros1.processes import ROS_PYTHON, RosSession, _clean_env, ros_missing
from cobot_casadi.integrations.ros1.roundtrip import ROUND_TRIP_PLAY_RATE, export_path_bags, round_trip
from cobot_casadi.integrations.ros1.rviz import MARKER_TOPIC, pose_indices, render_path, rviz_config
from cobot_casadi.integrations.ros1.tf_check import read_bag
from cobot_casadi.integrations.urdf_export import joint_names, urdf_root

# The pose ROS computes (robot_state_publisher/KDL from our URDF) vs our FK: both are double-precision
# chains of the same transforms, so only rounding separates them (the original issue's bound was 1e-6;
# issue #12: ~100x the measured value). Deterministic: shipped robots, seeded motions, one bag.
TOL_POSITION_M = 5e-14  # m; measured 7.0e-16 (cobot7 line), 6.8e-16 (panda, cobot7 circle/dense)
TOL_ROTATION_RAD = 1e-13  # rad; measured 1.5e-15 (cobot7 circle), 1.4e-15 (panda)
TOL_LINK_FRAME = 1e-13  # every link frame, max element error; measured 1.8e-15 (cobot7 line), 1.3e-15 (panda)

ROS_MISSING = ros_missing()
needs_ros = pytest.mark.skipif(ROS_MISSING is not None, reason=ROS_MISSING or "")


def _joint_motion(robot, m: int, dt: float, seed: int):
    """A smooth seeded joint-space motion inside the limits (for robots without a paper path)."""
    rng = np.random.default_rng(seed)
    t = np.arange(m) * dt
    amp = rng.uniform(0.1, 0.35, robot.n) * (robot.q_max - robot.q_min)
    w = rng.uniform(0.5, 2.0, robot.n)
    phase = rng.uniform(0, 2 * np.pi, robot.n)
    q = robot.q_mid + amp * np.sin(np.outer(t, w) + phase)
    qd = amp * w * np.cos(np.outer(t, w) + phase)
    return t, q, qd


# ---- export (PyPI rosbags only) --------------------------------------------------------------


def test_bag_holds_the_trajectory_exactly(tmp_path, robot):
    t, q, qd = _joint_motion(robot, 200, 0.01, seed=1)
    tau = np.sin(q)
    f = export_trajectory(robot, t, q, qd, tmp_path, "motion", effort=tau)
    assert f.samples == 200 and f.bag.exists() and f.yaml.exists()
    stamps, names, q_bag = read_bag(f.bag)
    assert stamps == [stamp_ns(START_STAMP + tk) for tk in t] == list(f.stamps_ns)
    assert all(n == joint_names(robot) for n in names)
    assert np.array_equal(q_bag, q)  # bit for bit


def test_thin_keeps_ends_and_spacing():
    t = np.arange(1001) * 1e-3
    k = thin(t, 50.0)
    assert k[0] == 0 and k[-1] == 1000 and len(k) == 51
    assert np.all(np.diff(t[k]) >= 0.02 - 1e-9)
    t2 = np.arange(1010) * 1e-3  # the last sample 9 ms after a kept one replaces it
    k2 = thin(t2, 50.0)
    assert k2[-1] == 1009 and np.all(np.diff(t2[k2]) >= 0.02 - 1e-9)
    assert list(thin(t, None)) == list(range(1001))


def test_yaml_floats_read_back_as_floats():
    assert yaml_float(1e-5) == "1.0e-05" and yaml_float(0.1) == "0.1" and yaml_float(-2.5e20) == "-2.5e+20"
    assert yaml_float(float("nan")) == ".nan" and yaml_float(-float("inf")) == "-.inf"
    for x in (1e-5, 3.14159, -2.5e20, 123456789.0, 5e-324):
        assert float(yaml_float(x)) == x


def test_export_rejects_bad_input(tmp_path, cobot7):
    t = np.arange(5) * 0.1
    with pytest.raises(ValueError, match="shape"):
        export_trajectory(cobot7, t, np.zeros((5, 6)), None, tmp_path)
    with pytest.raises(ValueError, match="increasing"):
        export_trajectory(cobot7, t[::-1], np.zeros((5, 7)), None, tmp_path)
    with pytest.raises(ValueError, match="non-finite"):
        export_trajectory(cobot7, t, np.full((5, 7), np.nan), None, tmp_path)


# ---- with Debian's ROS 1 ---------------------------------------------------------------------


@needs_ros
def test_yaml_is_a_joint_trajectory_for_genpy(tmp_path, cobot7):
    """ROS's own message class (genpy, as `rostopic pub -f` does) reads the YAML back exactly."""
    t, q, qd = _joint_motion(cobot7, 30, 0.02, seed=2)
    f = export_trajectory(cobot7, t, q, qd, tmp_path, "traj")
    script = (
        "import sys, json, yaml, genpy\n"
        "from trajectory_msgs.msg import JointTrajectory\n"
        "m = JointTrajectory(); genpy.message.fill_message_args(m, [yaml.safe_load(open(sys.argv[1]))])\n"
        "print(json.dumps({'names': m.joint_names, 'frame': m.header.frame_id,"
        " 'q': [list(p.positions) for p in m.points], 'qd': [list(p.velocities) for p in m.points],"
        " 't': [p.time_from_start.to_nsec() for p in m.points]}))\n"
    )
    res = subprocess.run([ROS_PYTHON, "-c", script, str(f.yaml)], capture_output=True, text=True, env=_clean_env(), timeout=60)
    if res.returncode != 0 and "trajectory_msgs" in res.stderr:
        pytest.fail("python3-trajectory-msgs is not installed (Debian): " + res.stderr.strip().splitlines()[-1])
    assert res.returncode == 0, res.stderr
    import json

    got = json.loads(res.stdout)
    assert got["names"] == joint_names(cobot7) and got["frame"] == urdf_root(cobot7) == "link0"
    assert np.array_equal(np.array(got["q"]), q) and np.array_equal(np.array(got["qd"]), qd)
    assert got["t"] == [stamp_ns(tk) for tk in t]


def _assert_round_trip(rt, expected_samples: dict):
    lines = []
    for r in rt.results:
        lines.append(f"{r.label}: {r.compared}/{r.samples} samples, {r.max_position_error_m:.2e} m, "
                     f"{r.max_rotation_error_rad:.2e} rad, frames {r.max_link_frame_error:.2e}, "
                     f"{r.lost_first_play} dropped by robot_state_publisher in the first play, {r.replays} replays")
    msg = "; ".join(lines)
    for r in rt.results:
        assert r.samples == expected_samples[r.label], msg
        assert r.joint_states_received == r.samples, f"rosbag play lost samples: {msg}"
        assert r.every_sample, f"robot_state_publisher published no /tf for {r.samples - r.compared} samples (first stamps {r.missing_stamps[:10]}): {msg}"
        assert r.max_position_error_m <= TOL_POSITION_M, msg
        assert r.max_rotation_error_rad <= TOL_ROTATION_RAD, msg
        assert r.max_link_frame_error <= TOL_LINK_FRAME, msg
    # everything it started is gone
    alive = [pid for pid in rt.pids if os.path.exists(f"/proc/{pid}") and "zombie" not in _state(pid)]
    assert not alive, f"processes still running: {alive}"
    assert rt.master_uri.startswith("http://127.0.0.1:")
    port = rt.master_uri.rsplit(":", 1)[1]
    assert f"127.0.0.1:{port}" in rt.listening and f"0.0.0.0:{port}" not in rt.listening
    print(msg, rt.timings, "private network" if rt.private_network else "host network")


def _state(pid: int) -> str:
    try:
        return open(f"/proc/{pid}/status").read().split("State:")[1].split("\n")[0].lower()
    except OSError:
        return "gone"


@needs_ros
def test_round_trip_both_paths_cobot7(tmp_path, cobot7):
    """The IK loop's circle and line (default settings), exported at 50 Hz and played by rosbag:
    the tool pose robot_state_publisher puts on /tf equals our FK on every played sample."""

    exported = export_path_bags(cobot7, ("circle", "line"), tmp_path)
    for run, f in exported.values():
        kept = thin(run.t, 50.0)
        _, _, q_bag = read_bag(f.bag)
        assert np.array_equal(q_bag, run.q[kept])  # the bag carries the IK result bit for bit
    rt = round_trip(cobot7, {name: f.bag for name, (_, f) in exported.items()}, rate=ROUND_TRIP_PLAY_RATE)
    _assert_round_trip(rt, {name: f.samples for name, (_, f) in exported.items()})


@needs_ros
def test_round_trip_panda_modified_dh(tmp_path, panda):
    """Modified DH through KDL too: a seeded joint motion of the Panda, 101 samples 20 ms apart, on the host network (no namespace)."""
    t, q, qd = _joint_motion(panda, 101, 0.02, seed=5)
    f = export_trajectory(panda, t, q, qd, tmp_path, "panda_motion")
    rt = round_trip(panda, {"motion": f.bag}, rate=ROUND_TRIP_PLAY_RATE, private_network=False)  # the plain path too
    _assert_round_trip(rt, {"motion": 101})


@needs_ros
def test_session_stops_what_it_started(tmp_path):
    with RosSession(tmp_path / "s") as s:
        s.start_master()
        pids = [p.pid for _, p in s.procs]
        assert s.master.getPid("/test")[0] == 1
    assert pids and all(not os.path.exists(f"/proc/{pid}") or "zombie" in _state(pid) for pid in pids)


# ---- RViz rendering (the `rviz` command) -----------------------------------------------------


def test_pose_indices_are_even_in_arc_length():

    s = np.linspace(0, 1, 1001) ** 3  # slow start: time-even samples crowd the beginning
    pts = np.c_[s, np.zeros_like(s), np.zeros_like(s)]
    idx = pose_indices(pts, 5, np.arange(1001))
    assert idx[0] == 0 and idx[-1] == 1000 and len(idx) == 5
    assert np.allclose(np.diff(s[idx]), 0.25, atol=0.01)


def test_rviz_config_names_our_frames_and_topics():

    text = rviz_config("base", (0.1, -0.2, 0.3), 1.8, -0.5, 0.35, 800, 600)
    for needle in ("Fixed Frame: base", "Robot Description: robot_description", f"Marker Topic: {MARKER_TOPIC}",
                   "Reference Frame: tool", "Width: 800", "Height: 600", "Distance: 1.8"):
        assert needle in text


RVIZ_MISSING = ros_missing(rviz=True)


@pytest.mark.skipif(os.environ.get("COBOT_CASADI_TEST_RVIZ") != "1",
                    reason="RViz rendering is not part of CI (~15 s, software GL): set COBOT_CASADI_TEST_RVIZ=1")
def test_rviz_renders_the_circle(tmp_path, cobot7):
    if RVIZ_MISSING:
        pytest.fail(RVIZ_MISSING)

    r = render_path(cobot7, "circle", tmp_path, poses=2, settle=1.0)
    assert len(r.pngs) == 2
    for png in [*r.pngs, r.overlay]:
        data = open(png, "rb").read()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and 10_000 < len(data) < 200_000


@needs_ros
def test_round_trip_dense_stream_replays_what_ros_drops(tmp_path, cobot7):
    """200 samples 1 ms apart: robot_state_publisher drops some (its subscriber keeps one message);
    those are played again from a sub-bag until every sample has its /tf, and all are compared."""
    t, q, qd = _joint_motion(cobot7, 200, 0.001, seed=9)
    f = export_trajectory(cobot7, t, q, qd, tmp_path, "dense")
    rt = round_trip(cobot7, {"dense": f.bag}, rate=1.0)
    _assert_round_trip(rt, {"dense": 200})
