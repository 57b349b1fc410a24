"""The ROS 2 era outputs of `ik` and `control` (docs/viewer.md):

* the rosbag2/MCAP bag, read back by an independent reader (PyPI `mcap` + `mcap-ros2-support`,
  Foxglove's reference implementation, not rosbags which wrote it): layout, counts, stamps, QoS,
  values, and /tf chained along the URDF's frames against this toolchain's FK at every sample;
* /robot_description through the project's URDF loader and through Pinocchio;
* the run folder (run.json, robot.urdf) and `cobot-casadi view` working on the folder alone;
* the viewer page in Debian's headless Chromium from file:// with the network off: no console
  errors or requests, one mesh per URDF visual, the drawn tool at FK(q(t)) (slider, setTime, every
  sample and midpoint), the link frames, the joint margins, play/pause, a screenshot; and a broken
  copy of the page that the harness must catch.

Runs are short (t_f = 1 s at dt = 10 ms for ik, 0.5 s for control) to keep this file under a minute.
"""
from __future__ import annotations

import base64
import hashlib
import json
import math
import re
import shutil
import time
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import model_of, needs_pinocchio
from cobot_casadi.analysis import reference_pinocchio as pref
from cobot_casadi.cli.main import main
from cobot_casadi.integrations.chromium import Chromium, find_chromium, INSTALL_HINT
from cobot_casadi.integrations.ros_bags import DESIRED_FRAME, ROS2_TOPICS, START_STAMP, stamp_ns
from cobot_casadi.integrations.run_folder import read_run_folder
from cobot_casadi.integrations.run_viewer import render_html, scene_from_urdf, viewer_data
from cobot_casadi.integrations.urdf_export import frame_links, joint_names, urdf_text
from cobot_casadi.numeric import reference as ref
from cobot_casadi.robot.urdf_import import load_urdf
from cobot_casadi.spatial.rotations import quaternion_from_rotation, rotation_from_yaw_pitch_roll

# Both rounding only and deterministic (the shipped cobot7, fixed runs): ~40-70x the measured worst (issue #12).
TOL_TF = 1e-13  # /tf chained vs the generated FK (both double-precision chains of the same transforms): measured 2.3e-15 (ik run, frames), 6.7e-16 (Pinocchio on /robot_description)
TOL_PAGE = 2e-14  # m; the drawn tool (three.js scene graph, doubles, V8's sin/cos) vs FK(q(t)): measured 2.8e-16 (cobot7 circle; continuous joint)
LATCHED = ("/robot_description", "/tf_static")
CHROMIUM = find_chromium()
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason=f"Chromium not installed ({INSTALL_HINT})")


# ---- the runs ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ik_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("ik") / "circle"
    rc = main(["ik", "cobot7", "--path", "circle", "--tf", "1", "--dt", "0.01", "--no-compare", "--no-figures",
               "--html", "--out", str(out)])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def control_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("control") / "line"
    rc = main(["control", "cobot7", "--path", "line", "--tf", "0.5", "--dt", "0.01", "--html", "--out", str(out)])
    assert rc == 0
    return out


def _csv(path: Path) -> dict[str, np.ndarray]:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return {name: rows[:, k] for k, name in enumerate(header)}


def _q(cols: dict, n: int) -> np.ndarray:
    return np.stack([cols[f"q{i}"] for i in range(1, n + 1)], axis=1)


# ---- reading the MCAP (mcap + mcap_ros2 only) ----------------------------------------------


def _read_mcap(bag_dir: Path) -> dict:
    files = sorted(bag_dir.glob("*.mcap"))
    assert [f.name for f in files] == [f"{bag_dir.name}.mcap"], files
    with open(files[0], "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header, summary = reader.get_header(), reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        messages = [(channel.topic, message.log_time, message.publish_time, msg)
                    for _, channel, message, msg in reader.iter_decoded_messages(log_time_order=True)]
    return {"header": header, "summary": summary, "metadata": metadata, "messages": messages}


def _stamp(msg_header) -> int:
    return msg_header.stamp.sec * 1_000_000_000 + msg_header.stamp.nanosec


def _quat_matrix(x, y, z, w) -> np.ndarray:
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _pose(transform) -> np.ndarray:
    T = np.eye(4)
    r, p = transform.rotation, transform.translation
    T[:3, :3] = _quat_matrix(r.x, r.y, r.z, r.w)
    T[:3, 3] = (p.x, p.y, p.z)
    return T


def _angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """The rotation angle between Ra and Rb, accurate near 0: 2 asin(|Ra − Rb|_F / √8)."""
    return 2.0 * math.asin(min(1.0, float(np.linalg.norm(Ra - Rb)) / math.sqrt(8.0)))


def _chain(frame: str, root: str, dynamic: dict, static: dict) -> np.ndarray:
    T = np.eye(4)
    for _ in range(100):
        if frame == root:
            return T
        parent, P = dynamic[frame] if frame in dynamic else static[frame]
        T, frame = P @ T, parent
    raise AssertionError("loop in /tf")


def _samples(bag: dict):
    """Per sample: (stamp, JointState, {child: (parent, T)} of its /tf); and /tf_static, /robot_description."""
    js, tf, static, description = {}, {}, {}, []
    for topic, log_time, publish_time, msg in bag["messages"]:
        assert log_time == publish_time
        if topic == "/joint_states":
            assert _stamp(msg.header) == log_time
            js[log_time] = msg
        elif topic == "/tf":
            assert all(_stamp(tr.header) == log_time for tr in msg.transforms)
            tf[log_time] = {tr.child_frame_id: (tr.header.frame_id, _pose(tr.transform)) for tr in msg.transforms}
        elif topic == "/tf_static":
            static.update({tr.child_frame_id: (tr.header.frame_id, _pose(tr.transform)) for tr in msg.transforms})
        elif topic == "/robot_description":
            description.append(msg.data)
    return js, tf, static, description


@pytest.mark.parametrize("kind", ["ik", "control"])
def test_mcap_layout_counts_and_stamps(kind, ik_dir, control_dir, cobot7):
    run_dir = ik_dir if kind == "ik" else control_dir
    bag = _read_mcap(run_dir / f"{kind}_ros2")
    cols = _csv(run_dir / f"{kind}.csv")
    m = len(cols["t"])
    stamps = [stamp_ns(START_STAMP + t) for t in cols["t"]]
    assert bag["header"].profile == "ros2" and bag["header"].library.startswith("rosbags")
    s = bag["summary"]
    channels = {c.topic: c for c in s.channels.values()}
    assert set(channels) == set(ROS2_TOPICS)
    for topic, ch in channels.items():
        schema = s.schemas[ch.schema_id]
        assert schema.name == ROS2_TOPICS[topic] and schema.encoding == "ros2msg"
        assert ch.message_encoding == "cdr"
        qos = ch.metadata["offered_qos_profiles"]
        assert ("durability: transient_local" in qos) == (topic in LATCHED), (topic, qos)
        assert "reliability: reliable" in qos
    expected = {"/robot_description": 1, "/tf_static": 1, "/joint_states": m, "/tf": m}
    by_id = dict(s.statistics.channel_message_counts)
    assert {topic: by_id[ch.id] for topic, ch in channels.items()} == expected
    assert s.statistics.message_count == 2 * m + 2
    assert (s.statistics.message_start_time, s.statistics.message_end_time) == (stamps[0], stamps[-1])
    assert "serialized_metadata" in bag["metadata"]["rosbag2"]
    meta_yaml = (run_dir / f"{kind}_ros2" / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in meta_yaml and "version: 9" in meta_yaml
    decoded = {t: sum(1 for x in bag["messages"] if x[0] == t) for t in ROS2_TOPICS}
    assert decoded == expected
    js, tf, static, description = _samples(bag)
    assert sorted(js) == sorted(tf) == stamps
    # values: exactly the CSV's (17 significant digits), names the URDF's joints
    q = _q(cols, 7)
    qd = np.stack([cols[("qdot" if kind == "ik" else "qd") + str(i)] for i in range(1, 8)], axis=1)
    for k, ns in enumerate(stamps):
        msg = js[ns]
        assert list(msg.name) == joint_names(cobot7)
        assert np.array_equal(msg.position, q[k]) and np.array_equal(msg.velocity, qd[k])
        if kind == "ik":
            assert len(msg.effort) == 0
    print(f"{kind}: {m} samples, {2 * m + 2} messages, {(run_dir / f'{kind}_ros2' / f'{kind}_ros2.mcap').stat().st_size} bytes")


@pytest.mark.parametrize("kind", ["ik", "control"])
def test_tf_chain_equals_fk_at_every_sample(kind, ik_dir, control_dir, cobot7):
    """/tf + /tf_static chained from the URDF's root: the tool and every fk_frames column equal the
    generated FK of the sample's q to TOL_TF, the desired frame the path's η_d."""
    run_dir = ik_dir if kind == "ik" else control_dir
    js, tf, static, _ = _samples(_read_mcap(run_dir / f"{kind}_ros2"))
    cols = _csv(run_dir / f"{kind}.csv")
    eta_d = np.stack([cols[f"eta_d_{c}"] for c in ("x", "y", "z", "psi", "theta", "phi")], axis=1)
    model = model_of(cobot7, "c")
    columns = frame_links(cobot7)
    moving_children = {f"link{i}" for i in range(1, 8)} | {DESIRED_FRAME}
    assert set(static) == {f"dh{i}" for i in range(8)} | {"tool"}
    worst = {"tool m": 0.0, "tool rad": 0.0, "frames": 0.0, "desired m": 0.0, "desired rad": 0.0}
    for k, ns in enumerate(sorted(js)):
        q = np.array(js[ns].position)
        dynamic = tf[ns]
        assert set(dynamic) == moving_children
        T_fk, F = model.fk(q), model.fk_frames(q)
        T_tf = _chain("tool", "link0", dynamic, static)
        worst["tool m"] = max(worst["tool m"], float(np.linalg.norm(T_tf[:3, 3] - T_fk[:3, 3])))
        worst["tool rad"] = max(worst["tool rad"], _angle(T_tf[:3, :3], T_fk[:3, :3]))
        for i, name in enumerate(columns):
            worst["frames"] = max(worst["frames"], float(np.max(np.abs(_chain(name, "link0", dynamic, static) - F[:, 4 * i:4 * i + 4]))))
        D = _chain(DESIRED_FRAME, "link0", dynamic, static)
        assert dynamic[DESIRED_FRAME][0] == "link0"
        worst["desired m"] = max(worst["desired m"], float(np.linalg.norm(D[:3, 3] - eta_d[k, :3])))
        worst["desired rad"] = max(worst["desired rad"], _angle(D[:3, :3], rotation_from_yaw_pitch_roll(eta_d[k, 3:])))
    print(kind, {key: f"{v:.2e}" for key, v in worst.items()})
    assert max(worst.values()) <= TOL_TF, worst


def test_control_effort_is_the_applied_torque(control_dir):
    js, _, _, _ = _samples(_read_mcap(control_dir / "control_ros2"))
    cols = _csv(control_dir / "control.csv")
    u = np.stack([cols[f"u{i}"] for i in range(1, 8)], axis=1)
    stamps = sorted(js)
    for k, ns in enumerate(stamps[:-1]):
        assert np.array_equal(js[ns].effort, u[k])
    assert len(js[stamps[-1]].effort) == 0 and np.all(np.isnan(u[-1]))  # no torque after the last sample


def _description(run_dir: Path, kind: str) -> str:
    _, _, _, description = _samples(_read_mcap(run_dir / f"{kind}_ros2"))
    assert len(description) == 1
    return description[0]


def test_robot_description_through_the_urdf_loader(ik_dir, cobot7, tmp_path):
    text = _description(ik_dir, "ik")
    assert text == urdf_text(cobot7) == (ik_dir / "robot.urdf").read_text()
    path = tmp_path / "description.urdf"
    path.write_text(text)
    imported = load_urdf(path, tip="tool", base="link0")
    assert [j.name for j in imported.joints] == joint_names(cobot7)
    assert np.array_equal(imported.q_min, cobot7.q_min) and np.array_equal(imported.q_max, cobot7.q_max)
    model = model_of(cobot7, "c")
    q = _q(_csv(ik_dir / "ik.csv"), 7)
    worst = max(float(np.max(np.abs(ref.tool_transform(imported, qk) - model.fk(qk)))) for qk in q)
    print(f"URDF loader on /robot_description: tool vs generated FK {worst:.2e}")
    assert worst <= TOL_TF


@needs_pinocchio
def test_robot_description_through_pinocchio(ik_dir, cobot7):
    import pinocchio as pin

    pm = pin.buildModelFromXML(_description(ik_dir, "ik"))
    data = pm.createData()
    tool = pm.getFrameId("tool")
    model = model_of(cobot7, "c")
    worst = 0.0
    for qk in _q(_csv(ik_dir / "ik.csv"), 7):
        pin.framesForwardKinematics(pm, data, pref.configuration(pm, qk))
        worst = max(worst, float(np.max(np.abs(data.oMf[tool].homogeneous - model.fk(qk)))))
    print(f"Pinocchio on /robot_description: tool vs generated FK {worst:.2e}")
    assert worst <= TOL_TF


def test_ros1_bag_format_still_writes_the_ros1_pair(tmp_path):
    out = tmp_path / "ros1"
    assert main(["ik", "cobot7", "--path", "line", "--tf", "0.2", "--dt", "0.01", "--no-compare", "--no-figures",
                 "--bag-format", "ros1", "--out", str(out)]) == 0
    assert (out / "ik.bag").stat().st_size > 0 and (out / "ik.yaml").stat().st_size > 0
    assert not (out / "ik_ros2").exists()
    index = json.loads((out / "run.json").read_text())
    assert index["bag"] == {"format": "ros1", "path": "ik.bag", "yaml": "ik.yaml"} and index["html"] is None


def test_quaternion_from_rotation_every_branch():
    rng = np.random.default_rng(4)
    cases = [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    cases += [rotation_from_yaw_pitch_roll(rng.uniform(-math.pi, math.pi, 3)) for _ in range(200)]
    for R in cases:
        x, y, z, w = quaternion_from_rotation(R)
        assert w >= 0 and abs(x * x + y * y + z * z + w * w - 1.0) < 1e-15
        assert np.max(np.abs(_quat_matrix(x, y, z, w) - R)) < 1e-15


# ---- the run folder and the page -----------------------------------------------------------


def test_view_rebuilds_the_page_from_the_folder_alone(ik_dir, tmp_path):
    """A copy of only run.json, robot.urdf and the CSV, elsewhere: `view` writes the same bytes as `ik --html`."""
    copy = tmp_path / "moved"
    copy.mkdir()
    for name in ("run.json", "robot.urdf", "ik.csv"):
        shutil.copy(ik_dir / name, copy / name)
    assert main(["view", str(copy)]) == 0
    assert (copy / "ik.html").read_bytes() == (ik_dir / "ik.html").read_bytes()
    assert main(["view", str(tmp_path / "nothing-here")]) == 2


def test_page_is_self_contained(ik_dir):
    page = (ik_dir / "ik.html").read_text()
    csp = re.search(r'<meta http-equiv="Content-Security-Policy" content="([^"]+)">', page).group(1)
    assert csp.startswith("default-src 'none'; script-src 'sha256-")
    assert not re.search(r"<(script|img|link|iframe)[^>]+(src|href)=", page)
    scripts = re.findall(r"<script>(.*?)</script>", page, flags=re.S)
    assert len(scripts) == 2
    for body in scripts:  # each executable script is allowed by its own hash, nothing else is
        assert "'sha256-" + base64.b64encode(hashlib.sha256(body.encode()).digest()).decode() + "'" in csp
    assert "Copyright 2010-2026 Three.js Authors" in page and "SPDX-License-Identifier: MIT" in page
    data = json.loads(re.search(r'<script id="run-data" type="application/json">(.*?)</script>', page, flags=re.S).group(1))
    cols = _csv(ik_dir / "ik.csv")
    assert np.array_equal(np.array(data["q"]), _q(cols, 7))  # the doubles themselves
    assert np.array_equal(np.array(data["t"]), cols["t"])


def _with_continuous_joint(robot, i: int):
    joints = list(robot.joints)
    joints[i] = replace(joints[i], type="continuous", q_min=None, q_max=None)
    return replace(robot, joints=tuple(joints))


def test_continuous_joint_has_no_margin(cobot7):
    robot = _with_continuous_joint(cobot7, 3)
    assert math.isinf(robot.joint_margins(robot.q_mid)[3])
    scene = scene_from_urdf(urdf_text(robot))
    j4 = next(j for j in scene["joints"] if j["name"] == "joint4")
    assert j4["type"] == "continuous" and j4["lower"] is None and j4["upper"] is None


# ---- in headless Chromium ------------------------------------------------------------------


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip(f"Chromium not installed ({INSTALL_HINT})")
    with Chromium(CHROMIUM) as b:
        yield b


def _interp(t_samples: np.ndarray, q: np.ndarray, t: float) -> np.ndarray:
    """q at t as the page interpolates it: a + w (b − a), exact at the samples."""
    k = int(np.clip(np.searchsorted(t_samples, t, side="right") - 1, 0, len(t_samples) - 1))
    if k == len(t_samples) - 1:
        return q[k].copy()
    w = (t - t_samples[k]) / (t_samples[k + 1] - t_samples[k])
    return q[k].copy() if w == 0 else q[k] + w * (q[k + 1] - q[k])


@needs_chromium
def test_viewer_in_headless_chromium(browser, ik_dir, cobot7, tmp_path):
    t_start = time.perf_counter()
    page = browser.open(ik_dir / "ik.html", wait_for="window.viewer && window.viewer.ready")
    t_loaded = time.perf_counter()
    run = read_run_folder(ik_dir)
    t, q = run.t, run.q
    model = model_of(cobot7, "c")
    fk = lambda qq: model.fk(qq)[:3, 3]  # noqa: E731
    visuals = len(ET.fromstring((ik_dir / "robot.urdf").read_text()).findall("link/visual"))
    assert page.evaluate("viewer.n_robot_meshes") == visuals == 16
    assert page.evaluate("viewer.n_meshes") == visuals + 1  # and the desired-path marker
    assert page.evaluate("viewer.matrixElementsType()") == "[object Array]"  # doubles, not float32
    gl = page.evaluate("viewer.webgl()")
    px = page.evaluate("viewer.drawnPixels()")
    assert gl["ok"] and px["drawn"] > 0.005 * px["total"], (gl, px)

    worst = {"setTime": 0.0, "probe": 0.0, "slider": 0.0, "frames": 0.0, "q": 0.0}
    for tt in (0.0, 0.01, 0.123456, 0.5, 0.777, 1.0):
        st = page.evaluate(f"viewer.setTime({json.dumps(tt)})")
        tool = np.array(page.evaluate("viewer.toolPosition()"))
        worst["setTime"] = max(worst["setTime"], float(np.max(np.abs(tool - fk(_interp(t, q, tt))))))
        worst["q"] = max(worst["q"], float(np.max(np.abs(np.array(st["q"]) - _interp(t, q, tt)))))
    # every sample and every midpoint, in one call (scene graph only)
    times = np.sort(np.concatenate([t, 0.5 * (t[1:] + t[:-1])]))
    for r in page.evaluate(f"viewer.probe({json.dumps(times.tolist())})"):
        worst["probe"] = max(worst["probe"], float(np.max(np.abs(np.array(r["tool"]) - fk(_interp(t, q, r["t"]))))))
    # every link frame of the URDF that fk_frames has, as drawn, at one time
    page.evaluate("viewer.setTime(0.37)")
    F = model.fk_frames(_interp(t, q, 0.37))
    for i, name in enumerate(frame_links(cobot7)):
        drawn = np.array(page.evaluate(f"viewer.linkMatrixWorld({json.dumps(name)})")).reshape(4, 4, order="F")
        worst["frames"] = max(worst["frames"], float(np.max(np.abs(drawn - F[:, 4 * i:4 * i + 4]))))
    margins = page.evaluate("viewer.jointMargins()")
    assert np.max(np.abs(np.array(margins) - cobot7.joint_margins(_interp(t, q, 0.37)))) < 1e-12
    # the slider, moved as a user's input event moves it
    for tt in (0.25, 0.6):
        page.evaluate("(() => { const s = document.getElementById('time'); s.value = %s; "
                      "s.dispatchEvent(new Event('input')); })()" % json.dumps(tt))
        st = page.evaluate("viewer.state()")
        assert st["t"] == tt and not st["playing"]
        tool = np.array(page.evaluate("viewer.toolPosition()"))
        worst["slider"] = max(worst["slider"], float(np.max(np.abs(tool - fk(_interp(t, q, tt))))))
    # play (a real click), half a second, pause (a second click)
    page.evaluate("viewer.setTime(0)")
    page.click("#play")
    time.sleep(0.5)
    playing = page.evaluate("viewer.state()")
    page.click("#play")
    paused = page.evaluate("viewer.state()")
    assert playing["playing"] and playing["t"] > 0.05 and not paused["playing"], (playing, paused)
    page.evaluate("viewer.setTime(0.7)")
    png = page.screenshot()
    shot = tmp_path / "viewer_cobot7_circle.png"
    shot.write_bytes(png)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    assert page.evaluate("viewer.errors") == []
    assert page.problems() == []
    assert page.requests == [page.url] and page.url.startswith("file://")
    print({k: f"{v:.1e}" for k, v in worst.items()}, f"{len(times)} probed times;",
          f"load {t_loaded - t_start:.1f} s, checks {time.perf_counter() - t_loaded:.1f} s; screenshot {len(png)} bytes")
    assert worst["q"] == 0.0 or worst["q"] < 1e-15
    assert max(worst.values()) <= TOL_PAGE, worst


@needs_chromium
def test_viewer_continuous_joint_in_chromium(browser, ik_dir, cobot7, tmp_path):
    """A continuous joint has no limits: no margin (null), drawn neutral; the tool still at FK."""
    robot = _with_continuous_joint(cobot7, 3)
    run = read_run_folder(ik_dir)
    data = viewer_data(urdf_text(robot), joint_names(robot), "tool", run.t, run.q, run.desired, run.errors)
    path = tmp_path / "continuous.html"
    path.write_text(render_html(data, "continuous joint 4"))
    page = browser.open(path, wait_for="window.viewer && window.viewer.ready")
    page.evaluate("viewer.setTime(0.42)")
    margins = page.evaluate("viewer.jointMargins()")
    expect = robot.joint_margins(_interp(run.t, run.q, 0.42))
    assert margins[3] is None and math.isinf(expect[3])
    assert np.max(np.abs(np.array([m for i, m in enumerate(margins) if i != 3]) - np.delete(expect, 3))) < 1e-12
    tool = np.array(page.evaluate("viewer.toolPosition()"))
    assert np.max(np.abs(tool - ref.tool_transform(robot, _interp(run.t, run.q, 0.42))[:3, 3])) <= TOL_PAGE
    assert page.problems() == [] and page.evaluate("viewer.errors") == []


@needs_chromium
def test_harness_catches_network_and_errors(browser, ik_dir, tmp_path):
    """The checks above are not blind. The page with an image from the web added: the CSP refuses
    it. A page without CSP that loads it and calls an undefined function: the request and the
    exception are reported."""
    good = (ik_dir / "ik.html").read_text()
    path = tmp_path / "with_image.html"
    path.write_text(good.replace("<body>", '<body><img src="https://example.com/x.png" alt="">', 1))
    page = browser.open(path, wait_for="window.viewer && window.viewer.ready")
    problems = page.problems()
    assert any("Content Security Policy" in p and "example.com" in p for p in problems), problems
    path = tmp_path / "no_csp.html"
    path.write_text('<!DOCTYPE html><html><body><img src="https://example.com/y.png" alt="">'
                    "<script>undefinedFunction();</script></body></html>")
    page = browser.open(path)
    problems = page.problems()
    assert "request: https://example.com/y.png" in problems, problems
    assert any(p.startswith("exception:") and "undefinedFunction" in p for p in problems), problems
