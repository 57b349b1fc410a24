// cobot-casadi run viewer: plays one `ik`/`control` run in 3D from the JSON in <script id="run-data">
// (written by cobot_casadi/integrations/run_viewer.py). A classic script on the global THREE (the
// vendored bundle): no modules, no network, works from file:// under the page's CSP.
//
// The robot is its URDF as a three.js scene graph: one Group per link holding the link's visuals,
// and per joint a fixed Group at the joint's origin with a Group under it that turns about (or
// moves along) the joint axis and carries the child link. three.js composes the world matrices
// (Matrix4.elements is a plain Array of doubles), so window.viewer.toolPosition() is the tool
// link's world position as the drawn scene graph has it, in the run's world frame (z up: the
// camera's up is z and the scene is not rotated).
(function () {
  'use strict';
  const errors = [];
  window.addEventListener('error', (e) => errors.push(String(e.message || e)));

  const data = JSON.parse(document.getElementById('run-data').textContent);
  const R = data.robot;
  const m = data.t.length;
  const t0 = data.t[0], tf = data.t[m - 1];
  const size = R.size;

  function mat4(rows) {  // row-major nested list -> Matrix4 (Matrix4.set takes row-major arguments)
    return new THREE.Matrix4().set(...rows[0], ...rows[1], ...rows[2], ...rows[3]);
  }
  function fixedGroup(name, rows) {
    const g = new THREE.Group();
    g.name = name;
    g.matrixAutoUpdate = false;
    g.matrix.copy(mat4(rows));
    return g;
  }

  // ---- the robot: links, visuals, joints -------------------------------------------------
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f5f7);
  const robotGroup = new THREE.Group();
  robotGroup.name = 'robot';
  scene.add(robotGroup);
  const links = new Map();
  const CYLINDER_Y_TO_Z = new THREE.Matrix4().makeRotationX(Math.PI / 2);  // three's cylinders run along y, URDF's along z
  for (const link of R.links) {
    const g = new THREE.Group();
    g.name = link.name;
    link.visuals.forEach((v, i) => {
      const geo = v.geometry;
      const geometry = geo.type === 'cylinder'
        ? new THREE.CylinderGeometry(geo.radius, geo.radius, geo.length, 24)
        : new THREE.SphereGeometry(geo.radius, 24, 16);
      const mesh = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ color: new THREE.Color(v.color), roughness: 0.55, metalness: 0.1 }));
      mesh.name = `${link.name}/visual${i}`;
      mesh.userData.material = v.material;
      mesh.matrixAutoUpdate = false;
      mesh.matrix.copy(mat4(v.origin));
      if (geo.type === 'cylinder') mesh.matrix.multiply(CYLINDER_Y_TO_Z);
      g.add(mesh);
    });
    links.set(link.name, g);
  }
  links.get(R.root).matrixAutoUpdate = false;  // the URDF's root is the world frame
  robotGroup.add(links.get(R.root));
  const jointNodes = new Map();  // joint name -> {joint, node}
  for (const j of R.joints) {
    const origin = fixedGroup(`${j.name}/origin`, j.origin);
    const node = new THREE.Group();
    node.name = j.name;
    origin.add(node);
    node.add(links.get(j.child));
    links.get(j.parent).add(origin);
    if (j.type !== 'fixed') jointNodes.set(j.name, { joint: j, node, axis: new THREE.Vector3(...j.axis) });
  }
  const moving = data.joint_names.map((name) => jointNodes.get(name));
  const nj = moving.length;
  const toolLink = links.get(R.tool);

  // the meshes that show a joint's limit margin: its child link's `joint` visuals (else the first one)
  const marginMeshes = moving.map(({ joint }) => {
    const own = links.get(joint.child).children.filter((o) => o.isMesh);
    const marked = own.filter((o) => o.userData.material === 'joint');
    return marked.length ? marked : own.slice(0, 1);
  });
  const neutral = marginMeshes.map((ms) => (ms.length ? ms[0].material.color.clone() : null));

  // ---- the desired path, its marker, the tool trace -------------------------------------
  function lineGeometry(flat) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(flat, 3));
    return g;
  }
  const desiredLine = new THREE.Line(lineGeometry(data.desired.flat()),
    new THREE.LineDashedMaterial({ color: 0x3366ff, dashSize: 0.015 * size, gapSize: 0.01 * size }));
  desiredLine.computeLineDistances();
  desiredLine.name = 'desired_path';
  desiredLine.renderOrder = 1;  // after the tool trace: where the two coincide, the dashes stay visible
  scene.add(desiredLine);
  const desiredMarker = new THREE.Mesh(new THREE.SphereGeometry(0.008 * size, 16, 12), new THREE.MeshBasicMaterial({ color: 0x3366ff }));
  desiredMarker.name = 'desired_marker';
  scene.add(desiredMarker);

  scene.add(new THREE.AmbientLight(0xffffff, 0.7));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(2 * size, -3 * size, 4 * size);
  scene.add(sun);
  const grid = new THREE.GridHelper(2 * size, 20, 0xb0b0b0, 0xdcdcdc);
  grid.rotation.x = Math.PI / 2;  // into the xy plane (the robot's world is z up)
  grid.name = 'floor_grid';
  scene.add(grid);
  const axes = new THREE.AxesHelper(0.2 * size);
  axes.name = 'world_axes';
  scene.add(axes);

  // ---- kinematics through the scene graph ------------------------------------------------
  const qNow = new Array(nj).fill(0);
  function applyQ(q) {
    for (let i = 0; i < nj; i++) {
      const { joint, node, axis } = moving[i];
      qNow[i] = q[i];
      if (joint.type === 'prismatic') node.position.copy(axis).multiplyScalar(q[i]);
      else node.quaternion.setFromAxisAngle(axis, q[i]);
    }
    scene.updateMatrixWorld(true);
  }
  const worldPosition = (obj) => new THREE.Vector3().setFromMatrixPosition(obj.matrixWorld);

  const trace = new Float64Array(3 * m);  // the drawn tool at every sample
  for (let k = 0; k < m; k++) {
    applyQ(data.q[k]);
    const p = worldPosition(toolLink);
    trace[3 * k] = p.x; trace[3 * k + 1] = p.y; trace[3 * k + 2] = p.z;
  }
  const traceGeometry = lineGeometry(Array.from(trace));
  const traceLine = new THREE.Line(traceGeometry, new THREE.LineBasicMaterial({ color: 0xff5500 }));
  traceLine.name = 'tool_trace';
  scene.add(traceLine);

  // ---- time ------------------------------------------------------------------------------
  let tNow = t0, kNow = 0;
  function sampleAt(t) {  // [k, w]: t_k <= t < t_{k+1}, w = (t - t_k)/(t_{k+1} - t_k)
    if (t <= t0) return [0, 0];
    if (t >= tf) return [m - 1, 0];
    let lo = 0, hi = m - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (data.t[mid] <= t) lo = mid; else hi = mid; }
    return [lo, (t - data.t[lo]) / (data.t[lo + 1] - data.t[lo])];
  }
  function lerpRow(rows, k, w) {  // exact at w = 0
    const a = rows[k];
    if (w === 0) return a.slice();
    const b = rows[k + 1];
    return a.map((v, i) => v + w * (b[i] - v));
  }
  // Robot.joint_margins: min(q − lower, upper − q)/(upper − lower); null for a joint without limits
  function jointMargins(q) {
    return moving.map(({ joint }, i) => (joint.lower === null ? null
      : Math.min(q[i] - joint.lower, joint.upper - q[i]) / (joint.upper - joint.lower)));
  }
  const marginColor = (f) => new THREE.Color().setHSL(Math.max(0, Math.min(1, 2 * f)) / 3, 0.85, 0.45);  // red at a limit, green mid-range

  function setTime(t, draw = true) {
    t = Math.max(t0, Math.min(tf, Number(t)));
    const [k, w] = sampleAt(t);
    tNow = t; kNow = k;
    applyQ(lerpRow(data.q, k, w));
    if (!draw) return;
    const margins = jointMargins(qNow);
    margins.forEach((f, i) => marginMeshes[i].forEach((mesh) => mesh.material.color.copy(f === null ? neutral[i] : marginColor(f))));
    desiredMarker.position.fromArray(lerpRow(data.desired, k, w));
    traceGeometry.setDrawRange(0, k + 1);
    scene.updateMatrixWorld(true);
    ui.update(margins);
    render();
  }

  // ---- rendering and camera --------------------------------------------------------------
  const view = document.getElementById('view');
  let renderer = null, renderError = null;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    view.appendChild(renderer.domElement);
  } catch (e) {
    renderError = String((e && e.message) || e);
    const note = document.createElement('div');
    note.className = 'nowebgl';
    note.textContent = 'WebGL is not available in this browser: ' + renderError;
    view.appendChild(note);
  }
  const camera = new THREE.PerspectiveCamera(40, 1, 0.005 * size, 50 * size);
  camera.up.set(0, 0, 1);
  applyQ(data.q[0]);
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  function include(x, y, z) { [x, y, z].forEach((v, i) => { lo[i] = Math.min(lo[i], v); hi[i] = Math.max(hi[i], v); }); }
  data.desired.forEach((p) => include(...p));
  for (let k = 0; k < m; k++) include(trace[3 * k], trace[3 * k + 1], trace[3 * k + 2]);
  links.forEach((g) => include(...worldPosition(g).toArray()));
  const target = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  const extent = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.1 * size);
  const orbit = { r: 2.4 * extent, azimuth: -1.0, polar: 1.15 };  // polar: angle from +z
  function placeCamera() {
    const s = Math.sin(orbit.polar);
    camera.position.set(target.x + orbit.r * s * Math.cos(orbit.azimuth), target.y + orbit.r * s * Math.sin(orbit.azimuth),
      target.z + orbit.r * Math.cos(orbit.polar));
    camera.lookAt(target);
  }
  function resize() {
    const w = view.clientWidth || 640, h = view.clientHeight || 480;
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    if (renderer) renderer.setSize(w, h, true);
  }
  let frames = 0;
  function render() {
    if (!renderer) return;
    placeCamera();
    renderer.render(scene, camera);
    frames++;
  }
  let drag = null;
  view.addEventListener('pointerdown', (e) => { drag = [e.clientX, e.clientY]; view.setPointerCapture(e.pointerId); });
  view.addEventListener('pointerup', () => { drag = null; });
  view.addEventListener('pointermove', (e) => {
    if (!drag) return;
    orbit.azimuth -= 0.01 * (e.clientX - drag[0]);
    orbit.polar = Math.max(0.05, Math.min(Math.PI - 0.05, orbit.polar - 0.01 * (e.clientY - drag[1])));
    drag = [e.clientX, e.clientY];
    render();
  });
  view.addEventListener('wheel', (e) => { e.preventDefault(); orbit.r *= Math.exp(0.001 * e.deltaY); render(); }, { passive: false });
  window.addEventListener('resize', () => { resize(); render(); });

  // ---- controls: slider, play/pause, speed -----------------------------------------------
  const slider = document.getElementById('time');
  const playButton = document.getElementById('play');
  const speed = document.getElementById('speed');
  const tLabel = document.getElementById('tlabel');
  slider.min = t0; slider.max = tf; slider.step = 'any'; slider.value = t0;
  slider.addEventListener('input', () => { pause(); setTime(Number(slider.value)); });
  let playing = false, lastStamp = null;
  function tick(stamp) {
    if (!playing) return;
    if (lastStamp !== null) {
      let t = tNow + Number(speed.value) * (stamp - lastStamp) / 1000;
      if (t > tf) t = t0;  // loop
      setTime(t);
    }
    lastStamp = stamp;
    requestAnimationFrame(tick);
  }
  function play() {
    if (playing) return;
    playing = true; lastStamp = null; playButton.textContent = 'pause';
    if (tNow >= tf) setTime(t0);
    requestAnimationFrame(tick);
  }
  function pause() { playing = false; playButton.textContent = 'play'; }
  playButton.addEventListener('click', () => (playing ? pause() : play()));
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target === document.body) { e.preventDefault(); playing ? pause() : play(); }
  });

  // ---- side panel: joint bars, error plot ------------------------------------------------
  const bars = document.getElementById('joints');
  const rows = moving.map(({ joint }) => {
    const row = document.createElement('div');
    row.className = 'jrow';
    const name = document.createElement('span'); name.className = 'jname'; name.textContent = joint.name; name.title = joint.name;
    const bar = document.createElement('span'); bar.className = 'jbar';
    const fill = document.createElement('span'); fill.className = 'jfill'; bar.appendChild(fill);
    const value = document.createElement('span'); value.className = 'jval';
    row.append(name, bar, value);
    bars.appendChild(row);
    return { fill, value, prismatic: joint.type === 'prismatic' };
  });
  const plot = document.getElementById('plot');
  const series = data.errors;
  const positive = series.flatMap((s) => s.values.filter((v) => v > 0));
  const logHi = Math.ceil(Math.log10(Math.max(...positive, 1e-300)));
  const logLo = Math.min(logHi - 1, Math.floor(Math.log10(Math.max(Math.min(...positive, 1), 1e-17))));
  function drawPlot() {
    const ctx = plot.getContext('2d');
    const W = plot.width, H = plot.height, L = 44, Rm = 8, T = 8, B = 20;
    const x = (t) => L + (W - L - Rm) * (t - t0) / ((tf - t0) || 1);
    const y = (v) => T + (H - T - B) * (logHi - Math.log10(Math.max(v, 10 ** logLo))) / (logHi - logLo);
    ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
    ctx.font = '10px "DejaVu Sans", sans-serif';
    ctx.strokeStyle = '#e4e4e4'; ctx.fillStyle = '#666';
    const step = Math.max(1, Math.ceil((logHi - logLo) / 6));
    for (let e = logLo; e <= logHi; e += step) {
      ctx.beginPath(); ctx.moveTo(L, y(10 ** e)); ctx.lineTo(W - Rm, y(10 ** e)); ctx.stroke();
      ctx.fillText(`1e${e}`, 4, y(10 ** e) + 3);
    }
    ctx.strokeStyle = '#999'; ctx.strokeRect(L, T, W - L - Rm, H - T - B);
    series.forEach((s, si) => {
      ctx.strokeStyle = s.color; ctx.lineWidth = 1.4; ctx.beginPath();
      s.values.forEach((v, k) => (k ? ctx.lineTo(x(data.t[k]), y(v)) : ctx.moveTo(x(data.t[k]), y(v))));
      ctx.stroke();
      ctx.fillStyle = s.color;
      const vmax = Math.max(...s.values);
      ctx.fillText(`${s.label} (${s.unit}), max ${vmax.toExponential(2)}`, L + 5, T + 11 + 12 * si);
    });
    ctx.fillStyle = '#333';
    ctx.fillText(`${t0.toFixed(2)} s`, L, H - 6);
    ctx.fillText(`${tf.toFixed(2)} s`, W - Rm - 36, H - 6);
    ctx.strokeStyle = '#d00'; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(x(tNow), T); ctx.lineTo(x(tNow), H - B); ctx.stroke();
  }
  const ui = {
    update(margins) {
      slider.value = tNow;
      tLabel.textContent = `t = ${tNow.toFixed(3)} s`;
      rows.forEach((r, i) => {
        const f = margins[i];
        r.fill.style.width = f === null ? '100%' : `${(100 * Math.max(0, Math.min(1, 2 * f))).toFixed(1)}%`;
        r.fill.style.background = f === null ? '#b8c4d6' : marginColor(f).getStyle();
        r.value.textContent = `${qNow[i].toFixed(3)} ${r.prismatic ? 'm' : 'rad'}` + (f === null ? ' ∞' : '');
      });
      drawPlot();
    },
  };

  // ---- state for tests -------------------------------------------------------------------
  function meshesUnder(root) { let n = 0; root.traverse((o) => { if (o.isMesh) n++; }); return n; }
  window.viewer = {
    revision: THREE.REVISION,
    n_samples: m,
    t_range: [t0, tf],
    joint_names: data.joint_names.slice(),
    get n_meshes() { return meshesUnder(scene); },
    get n_robot_meshes() { return meshesUnder(robotGroup); },
    setTime(t) { pause(); setTime(t); return this.state(); },
    state() { return { t: tNow, k: kNow, q: qNow.slice(), playing }; },
    toolPosition() { toolLink.updateWorldMatrix(true, false); return worldPosition(toolLink).toArray(); },
    // the world matrix (column-major elements) of a link's group, as drawn
    linkMatrixWorld(name) { const g = links.get(name); g.updateWorldMatrix(true, false); return g.matrixWorld.elements.slice(); },
    matrixElementsType() { return Object.prototype.toString.call(toolLink.matrixWorld.elements); },
    // many times in one call, scene graph only (no UI, no rendering): [{t, k, q, tool}]
    probe(times) {
      const keep = tNow;
      const out = times.map((t) => { setTime(t, false); return { t: tNow, k: kNow, q: qNow.slice(), tool: worldPosition(toolLink).toArray() }; });
      setTime(keep);
      return out;
    },
    jointMargins() { return jointMargins(qNow); },
    jointColors() { return marginMeshes.map((ms) => (ms.length ? ms[0].material.color.getHexString() : null)); },
    tracePoint(k) { return [trace[3 * k], trace[3 * k + 1], trace[3 * k + 2]]; },
    play, pause,
    // render now and count the pixels that differ from the background (WebGL drew something)
    drawnPixels() {
      if (!renderer) return { drawn: 0, total: 0 };
      render();
      const gl = renderer.getContext(), w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
      const px = new Uint8Array(4 * w * h);
      gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
      const hex = scene.background.getHex();  // sRGB, as the canvas holds it (Color.r/g/b are linear)
      const br = (hex >> 16) & 255, bg = (hex >> 8) & 255, bb = hex & 255;
      let n = 0;
      for (let i = 0; i < px.length; i += 4) if (Math.abs(px[i] - br) + Math.abs(px[i + 1] - bg) + Math.abs(px[i + 2] - bb) > 24) n++;
      return { drawn: n, total: w * h };
    },
    webgl: () => (renderer ? { ok: true, frames, drawCalls: renderer.info.render.calls } : { ok: false, error: renderError }),
    errors,
    ready: false,
  };
  resize();
  setTime(data.start_time === undefined ? t0 : data.start_time);
  window.viewer.ready = true;
})();
