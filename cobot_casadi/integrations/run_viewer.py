"""The 3D viewer of a run: one self-contained HTML file that plays q(t) on the robot's URDF.

The page inlines everything it needs, so it opens from ``file://`` with no network: the run's data
as JSON, three.js (the vendored r187 bundle ``viewer_web/vendor/three.iife.min.js``, MIT, its
licence block inside), the viewer (``viewer_web/viewer.js``) and its style. A Content-Security-Policy
allows exactly those inline scripts and the style (by their sha256) and nothing else: no request
can leave the page, even if code tried.

What it draws (``viewer_web/viewer.js``):

* the robot from its URDF (:func:`scene_from_urdf`): every ``<visual>`` (cylinders and spheres, as
  :mod:`cobot_casadi.integrations.urdf_export` writes them) as one mesh in its link, the links as
  a three.js scene graph: per joint a fixed group at the origin and one that turns about (moves
  along) the axis by q, so the drawn poses are composed by three.js from q alone;
* the desired tool path (dashed) with a marker at η_d(t), and the tool trace up to t;
* a time slider, play/pause (real time, 0.25×/1×/4×, looping), drag to orbit, wheel to zoom;
* each joint's limit margin ``min(q − lower, upper − q)/(upper − lower)`` (:meth:`Robot.joint_margins`)
  as a bar and as the colour of the joint's axis cylinder, red at a limit, green mid-range; a
  continuous joint has no limits (margin +∞: shown neutral);
* the error curves (log scale) with a cursor at t.

Between samples the page interpolates q linearly (exact at the samples). ``window.viewer`` exposes
the state for tests (``n_robot_meshes``, ``setTime(t)``, ``toolPosition()`` read from the tool
link's world matrix in the drawn scene graph, ``probe(times)``, ``jointMargins()``,
``drawnPixels()``, ...).

>>> from cobot_casadi.robot import load_robot
>>> from cobot_casadi.integrations.urdf_export import urdf_text
>>> scene = scene_from_urdf(urdf_text(load_robot("cobot7")))
>>> scene["root"], len(scene["links"]), sum(len(link["visuals"]) for link in scene["links"])
('link0', 17, 16)
"""
from __future__ import annotations

import base64
import hashlib
import html
import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .. import __version__
from ..spatial.rotations import transform_from_xyz_rpy

ASSETS = Path(__file__).resolve().parent / "viewer_web"
THREE_BUNDLE = ASSETS / "vendor" / "three.iife.min.js"
THREE_LICENSE = ASSETS / "vendor" / "three.LICENSE"
FORMAT = "cobot-casadi-viewer/1"
# Colours of the error curves, in order.
SERIES_COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd")
MOVING = ("revolute", "continuous", "prismatic")


class ViewerError(ValueError):
    """The run cannot be drawn (its URDF or samples do not fit together)."""


# ---- the robot, from its URDF ----------------------------------------------------------------


def _numbers(el, attr: str, n: int, default: tuple) -> tuple[float, ...]:
    text = None if el is None else el.get(attr)
    if text is None:
        return default
    v = tuple(float(x) for x in text.split())
    if len(v) != n or not all(math.isfinite(x) for x in v):
        raise ViewerError(f"<{el.tag} {attr}={text!r}>: expected {n} finite numbers")
    return v


def _origin_rows(el) -> list[list[float]]:
    o = None if el is None else el.find("origin")
    T = transform_from_xyz_rpy(_numbers(o, "xyz", 3, (0.0, 0.0, 0.0)), _numbers(o, "rpy", 3, (0.0, 0.0, 0.0)))
    return T.tolist()


def _hex(rgba) -> str:
    return "#" + "".join(f"{round(255 * min(1.0, max(0.0, c))):02x}" for c in rgba[:3])


def scene_from_urdf(text: str) -> dict:
    """The URDF's tree and visuals as the page draws them: ``root``, ``links`` (name, visuals:
    origin 4x4 rows, geometry ``{type: cylinder, radius, length}`` or ``{type: sphere, radius}``,
    material name, colour), ``joints`` (name, type, parent, child, origin 4x4 rows, unit axis,
    lower/upper or None). Boxes and meshes are not drawn (the exported URDF has none)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ViewerError(f"the run's URDF is not XML: {exc}") from None
    materials = {}
    for mat in root.findall("material"):
        color = mat.find("color")
        if color is not None:
            materials[mat.get("name")] = _numbers(color, "rgba", 4, (0.7, 0.7, 0.7, 1.0))
    links, children = [], set()
    for link in root.findall("link"):
        visuals = []
        for v in link.findall("visual"):
            geometry = v.find("geometry")
            shape = None if geometry is None else next(iter(geometry), None)
            if shape is None or shape.tag not in ("cylinder", "sphere"):
                continue
            if shape.tag == "cylinder":
                geo = {"type": "cylinder", "radius": float(shape.get("radius")), "length": float(shape.get("length"))}
            else:
                geo = {"type": "sphere", "radius": float(shape.get("radius"))}
            mat = v.find("material")
            name = None if mat is None else mat.get("name")
            inline = None if mat is None or mat.find("color") is None else _numbers(mat.find("color"), "rgba", 4, ())
            rgba = inline or materials.get(name, (0.7, 0.7, 0.72, 1.0))
            visuals.append({"origin": _origin_rows(v), "geometry": geo, "material": name, "color": _hex(rgba)})
        links.append({"name": link.get("name"), "visuals": visuals})
    joints = []
    for j in root.findall("joint"):
        kind = j.get("type")
        parent, child = j.find("parent").get("link"), j.find("child").get("link")
        children.add(child)
        entry = {"name": j.get("name"), "type": kind, "parent": parent, "child": child, "origin": _origin_rows(j),
                 "axis": None, "lower": None, "upper": None}
        if kind in MOVING:
            axis = np.array(_numbers(j.find("axis"), "xyz", 3, (1.0, 0.0, 0.0)))
            entry["axis"] = (axis / np.linalg.norm(axis)).tolist()
            limit = j.find("limit")
            if kind != "continuous" and limit is not None:
                entry["lower"], entry["upper"] = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
        elif kind != "fixed":
            raise ViewerError(f"joint {entry['name']!r}: type {kind!r} is not drawn (fixed, revolute, continuous, prismatic)")
        joints.append(entry)
    roots = [link["name"] for link in links if link["name"] not in children]
    if len(roots) != 1:
        raise ViewerError(f"the run's URDF has {len(roots)} root links: {roots[:5]}")
    return {"root": roots[0], "links": links, "joints": joints}


# ---- the page's data -------------------------------------------------------------------------


def viewer_data(urdf: str, joint_names, tool_link: str, t, q, desired, errors, start_time: float | None = None) -> dict:
    """The JSON the page reads. `joint_names`: the q columns' URDF joints; `tool_link`: the link
    whose origin is the tool; t (m,), q (m, n), desired (m, 3) desired tool positions; `errors`:
    [(label, unit, values (m,))] drawn on a log scale."""
    scene = scene_from_urdf(urdf)
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    desired = np.asarray(desired, dtype=float)
    m = len(t)
    names = list(joint_names)
    if m < 1 or q.shape != (m, len(names)) or desired.shape != (m, 3):
        raise ViewerError(f"samples: t {t.shape}, q {q.shape} for {len(names)} joints, desired {desired.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0) and np.all(np.isfinite(q)) and np.all(np.isfinite(desired))):
        raise ViewerError("samples: t must be finite and increasing, q and the desired path finite")
    moving = {j["name"]: j for j in scene["joints"] if j["type"] != "fixed"}
    missing = [n for n in names if n not in moving]
    if missing or len(names) != len(moving):
        raise ViewerError(f"the q columns {names} are not the URDF's moving joints {sorted(moving)}")
    if tool_link not in {link["name"] for link in scene["links"]}:
        raise ViewerError(f"tool link {tool_link!r} is not a link of the URDF")
    series = []
    for i, (label, unit, values) in enumerate(errors):
        v = np.asarray(values, dtype=float).reshape(-1)
        if v.shape != (m,) or not np.all(np.isfinite(v)):
            raise ViewerError(f"error series {label!r}: expected {m} finite values")
        series.append({"label": label, "unit": unit, "values": v.tolist(), "color": SERIES_COLORS[i % len(SERIES_COLORS)]})
    reach = _reach(scene, tool_link)
    data = {"format": FORMAT, "robot": {**scene, "tool": tool_link, "size": reach}, "joint_names": names,
            "t": t.tolist(), "q": q.tolist(), "desired": desired.tolist(), "errors": series}
    if start_time is not None:
        data["start_time"] = float(start_time)
    return data


def _reach(scene: dict, tool_link: str) -> float:
    """The scale of the scene's helpers (grid, markers): the summed joint offsets from the root to the tool link."""
    parent_joint = {j["child"]: j for j in scene["joints"]}
    total, link = 0.0, tool_link
    while link in parent_joint:
        j = parent_joint[link]
        total += float(np.linalg.norm(np.asarray(j["origin"])[:3, 3]))
        link = j["parent"]
    return max(total, 0.1)


# ---- the page --------------------------------------------------------------------------------


def _inline_safe(text: str, what: str) -> str:
    """`text` if it can sit inside <script>/<style> as is (no closing tag, no comment opener)."""
    if re.search(r"</(script|style)", text, re.IGNORECASE) or "<!--" in text:
        raise ViewerError(f"{what} contains '</script', '</style' or '<!--': cannot be inlined")
    return text


def _csp_hash(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode() + "'"


def three_revision() -> str:
    """three.js's REVISION in the vendored bundle."""
    mt = re.search(r'="(\d{3})"', THREE_BUNDLE.read_text(encoding="utf-8")[:200_000])
    return mt.group(1) if mt else "?"


def render_html(data: dict, title: str, subtitle: str = "") -> str:
    """The self-contained page of `data` (:func:`viewer_data`). Deterministic: the same data give
    the same bytes. Floats are written by ``json.dumps`` (shortest round trip), so the page
    parses back the same doubles."""
    three = _inline_safe(THREE_BUNDLE.read_text(encoding="utf-8"), "three.js")
    viewer = _inline_safe((ASSETS / "viewer.js").read_text(encoding="utf-8"), "viewer.js")
    style = _inline_safe((ASSETS / "viewer.css").read_text(encoding="utf-8"), "viewer.css")
    # '<' escaped: the JSON can hold no '</script>' or '<!--'; JSON.parse reads \u003c back as '<'
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    csp = (f"default-src 'none'; script-src {_csp_hash(three)} {_csp_hash(viewer)}; style-src {_csp_hash(style)}; "
           "img-src data: blob:; base-uri 'none'; form-action 'none'")
    parts = {"CSP": csp, "GENERATOR": f"cobot-casadi {__version__}", "TITLE": html.escape(title),
             "SUBTITLE": html.escape(subtitle), "STYLE": style, "DATA": blob, "THREE": three, "VIEWER": viewer,
             "THREE_REVISION": three_revision()}
    template = (ASSETS / "viewer.html").read_text(encoding="utf-8")
    # one pass over the template only: the inserted text is never scanned for placeholders
    return re.sub(r"@@([A-Z_]+)@@", lambda mt: parts[mt.group(1)], template)
