// The torquelab-viewer page: draws the frames the server pushes on /ws (already decimated to display
// rate by the server). The robot comes from /robot.json and its URDF; joints are set by name in the
// robot config's order. window.torquelabViewer exposes what the page applied, for tests.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import URDFLoader from 'urdf-loader/URDFLoader.js';

const FORCE_SCALE = 0.02;  // m of arrow per N (10 N: 20 cm)
const $ = (id) => document.getElementById(id);

// ---- scene ----
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
$('scene').appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x2a2d33);
const camera = new THREE.PerspectiveCamera(40, window.innerWidth / window.innerHeight, 0.01, 50);
camera.position.set(1.9, 1.3, 1.9);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0.45, 0);
controls.update();
scene.add(new THREE.HemisphereLight(0xffffff, 0x444450, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(2, 4, 3);
scene.add(sun);
const grid = new THREE.GridHelper(3, 30, 0x555a62, 0x3a3e45);
scene.add(grid);

// `world` turns the robot's base frame so that −gravity points up on screen.
const world = new THREE.Group();
scene.add(world);
let robot = null, desc = null, robotVersion = -1, robotLoading = false;
let table = null, goal = null, arrow = null, contact = null;

function alignUp(gravity) {
  const g = new THREE.Vector3(...gravity);
  const up = g.lengthSq() > 0 ? g.clone().negate().normalize() : new THREE.Vector3(0, 0, 1);
  world.quaternion.setFromUnitVectors(up, new THREE.Vector3(0, 1, 0));
  return up;
}

function buildExtras(up) {
  for (const o of [table, goal, arrow, contact]) if (o) o.parent.remove(o);
  table = goal = arrow = contact = null;
  if (desc.table.enabled) {
    // The table of robot.yaml: a slab whose top is the plane z = height of the base frame.
    // 0.8 m × 1.2 m in front of the base (+x of the base frame, where the tour presses).
    const geo = new THREE.BoxGeometry(0.8, 1.2, 0.04);
    table = new THREE.Mesh(geo, new THREE.MeshStandardMaterial({ color: 0x8a6f4d, roughness: 0.9 }));
    table.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), up);
    table.position.copy(up.clone().multiplyScalar(desc.table.height - 0.02));
    table.position.add(new THREE.Vector3(0.7, 0, 0).projectOnPlane(up));
    world.add(table);
  }
  goal = new THREE.Group();
  const ghost = new THREE.Mesh(new THREE.SphereGeometry(Math.max(desc.tip_radius, 0.01) * 1.8, 20, 14),
    new THREE.MeshStandardMaterial({ color: 0x3fd0ff, transparent: true, opacity: 0.45 }));
  goal.add(ghost, new THREE.AxesHelper(0.08));
  goal.visible = false;
  robot.add(goal);
  arrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.1, 0xffe14d, 0.03, 0.018);
  arrow.visible = false;
  // Drawn over the arm (it starts inside the tool): no depth test, drawn last.
  for (const m of [arrow.line.material, arrow.cone.material]) { m.depthTest = false; m.transparent = true; }
  arrow.renderOrder = 10;
  scene.add(arrow);
  contact = new THREE.Mesh(new THREE.CylinderGeometry(0.02, 0.02, 0.003, 24),
    new THREE.MeshStandardMaterial({ color: 0xff2f7d, emissive: 0x661030 }));
  contact.visible = false;
  scene.add(contact);
}

async function loadRobot() {
  if (robotLoading) return;
  robotLoading = true;
  try {
    const r = await (await fetch('/robot.json')).json();
    if (!r.robot) {
      robotVersion = -1;
      showRobotError(r.error || 'waiting for the HAL to name its robot');
      return;
    }
    const loader = new URDFLoader();
    const urdfText = await (await fetch(r.robot.urdf)).text();
    const model = loader.parse(urdfText);
    if (robot) world.remove(robot);
    desc = r.robot;
    robot = model;
    for (const [name, v] of Object.entries(desc.locked_joints)) if (robot.joints[name]) robot.setJointValue(name, v);
    world.add(robot);
    buildExtras(alignUp(desc.gravity));
    robotVersion = desc.version;
    fitCamera();
    showRobotError('');
  } finally {
    robotLoading = false;
  }
}

function fitCamera() {
  world.updateMatrixWorld(true);
  const box = new THREE.Box3().setFromObject(robot);
  const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
  controls.target.copy(c);
  camera.position.copy(c.clone().add(new THREE.Vector3(1.1, 0.55, 1.1).multiplyScalar(Math.max(size, 0.6))));
  controls.update();
}

let robotError = '';
function showRobotError(e) { robotError = e; }

// ---- frames ----
const applied = { seq: null, angles: {}, frames: 0, tick: null, replay_t: null };
let lastFrame = null, connected = false;

function fmt(x, d = 1) { return (x === null || x === undefined || Number.isNaN(x)) ? '—' : Number(x).toFixed(d); }
function set(id, html, cls = '') { const e = $(id); e.innerHTML = html; e.className = cls; }
function esc(s) { return String(s).replace(/[&<>]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;' }[c])); }

function applyFrame(f) {
  lastFrame = f;
  if (f.robot_version !== robotVersion && !robotLoading) loadRobot();
  if (robot && desc && f.joint_state && robotVersion === f.robot_version) {
    const q = f.joint_state.position;
    desc.joints.forEach((name, i) => { if (i < q.length) robot.setJointValue(name, q[i]); });
    world.updateMatrixWorld(true);
    applied.seq = f.joint_state.seq;
    applied.angles = Object.fromEntries(desc.joints.map((n) => [n, robot.joints[n].angle]));
    applied.tick = f.server.tick;
    applied.replay_t = f.replay ? f.replay.t : null;
    applied.frames++;
  }
  if (robot && desc) drawExtras(f);
  panel(f);
}

function drawExtras(f) {
  // Measured wrench: the force the tool exerts on the flange, in the sensor frame, drawn at the sensor.
  const sensor = desc.sensor_frame && robot.links[desc.sensor_frame];
  if (arrow) {
    arrow.visible = false;
    if (sensor && f.wrench && f.wrench.status !== 2 && f.wrench.status !== 3) {
      const F = new THREE.Vector3(...f.wrench.force);
      const n = F.length();
      if (n > 0.05) {
        const qs = sensor.getWorldQuaternion(new THREE.Quaternion());
        arrow.position.copy(sensor.getWorldPosition(new THREE.Vector3()));
        arrow.setDirection(F.clone().applyQuaternion(qs).normalize());
        const len = Math.max(n * FORCE_SCALE, 0.02);
        arrow.setLength(len, Math.min(0.04, len * 0.35), Math.min(0.025, len * 0.2));
        arrow.visible = true;
      }
    }
  }
  // Contact point: the tip sphere touching the table plane (its lowest point at or below the surface).
  if (contact) {
    contact.visible = false;
    const tip = robot.links[desc.tip_frame];
    if (tip && desc.table.enabled) {
      const p = robot.worldToLocal(tip.getWorldPosition(new THREE.Vector3()));
      if (p.z - desc.tip_radius <= desc.table.height + 0.001) {
        const c = robot.localToWorld(new THREE.Vector3(p.x, p.y, desc.table.height));
        contact.position.copy(c);
        contact.quaternion.copy(world.quaternion).multiply(new THREE.Quaternion().setFromUnitVectors(
          new THREE.Vector3(0, 1, 0), new THREE.Vector3(0, 0, 1)));
        contact.visible = true;
      }
    }
  }
  if (goal) {
    goal.visible = !!f.goal;
    if (f.goal) {
      goal.position.set(...f.goal.xyz);
      const [w, x, y, z] = f.goal.quat_wxyz;
      goal.quaternion.set(x, y, z, w);
    }
  }
}

function panel(f) {
  $('mode').textContent = f.mode === 'replay' ? '— replay' : '— live';
  const h = f.hal, s = f.supervisor;
  set('p-robot', h ? `${esc(h.robot)} (${esc(h.backend)})` : (desc ? esc(desc.name) : '—') +
    (robotError ? ` <span class="bad">${esc(robotError)}</span>` : ''));
  if (h) {
    const cls = h.state === 'enabled' ? 'ok' : (h.state === 'hold' || h.state === 'disabled' ? 'warn' : 'bad');
    set('p-hal', `${esc(h.state)}${h.reason ? ' — ' + esc(h.reason) : ''}${h.restarts ? ` (restarted ${h.restarts}×)` : ''}`, cls);
    set('p-halloop', `${h.cycles} cycles, ${h.overruns} overruns, period p99 ${fmt(h.period_p99_us)} µs, ` +
      `cmd latency p50/p99 ${fmt(h.cmd_latency_p50_us)}/${fmt(h.cmd_latency_p99_us)} µs, watchdog trips ${h.watchdog_trips}`);
  } else { set('p-hal', 'no HAL status', 'bad'); set('p-halloop', '—'); }
  if (s) {
    set('p-ctrl', esc(s.active) + (s.commanding ? '' : ' (not commanding)'), s.active === 'hold' ? 'warn' : 'ok');
    set('p-blend', s.blending_to ? `→ ${esc(s.blending_to)} ${fmt(100 * s.blend_progress, 0)} %` : 'none');
    set('p-suploop', `compute p50/p99 ${fmt(s.compute_p50_us)}/${fmt(s.compute_p99_us)} µs, latency p50/p99 ` +
      `${fmt(s.latency_p50_us)}/${fmt(s.latency_p99_us)} µs, ${s.overruns} overruns`);
  } else { set('p-ctrl', 'no supervisor status', 'bad'); set('p-blend', '—'); set('p-suploop', '—'); }
  set('p-fallback', f.last_fallback ? `${esc(f.last_fallback.reason)} (${fmt(f.last_fallback.age_s)} s ago)` : 'none',
    f.last_fallback ? 'warn' : '');
  if (f.wrench) {
    const F = f.wrench.force;
    set('p-force', `|F| ${fmt(Math.hypot(...F), 2)} N  [${F.map((x) => fmt(x, 2)).join(', ')}] in ${esc(f.wrench.frame)}`);
  } else set('p-force', '—');
  set('p-goal', f.goal ? `pose [${f.goal.xyz.map((x) => fmt(x, 3)).join(', ')}] m` : 'none');
  const inp = f.input;
  set('p-input', `${fmt(f.server.input_hz, 0)} joint states/s; ${inp.malformed_total} malformed` +
    (inp.last_error ? ` — ${esc(inp.last_error)}` : ''), inp.malformed_total ? 'bad' : '');
  set('p-server', `${f.server.rate_hz} frames/s to ${f.server.clients} browser(s), ${f.server.frames_dropped} dropped`);
  let banner = '';
  if (!connected) banner = 'viewer server not reachable: reconnecting…';
  else if (f.no_state && h && h.paused && h.age_s >= 0 && h.age_s < 1) {
    banner = `lockstep HAL paused at its gate (cycle ${h.cycles}): no new joint state until it runs on`;
  } else if (f.no_state) {
    banner = f.state_age_s < 0 ? `no joint state has arrived on ${esc(f.prefix)}_JOINT_STATE (is the stack running? --prefix, --lcm-url?)`
      : `no joint state for ${fmt(f.state_age_s)} s on ${esc(f.prefix)}_JOINT_STATE: the stack stopped or restarts`;
  }
  $('banner').innerHTML = banner;
  $('banner').classList.toggle('hidden', !banner);
  if (f.replay) replayControls(f.replay);
}

// ---- replay controls ----
let ws = null, timeline = null, dragging = false;
function send(o) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(o)); }
$('play').onclick = () => send({ cmd: lastFrame && lastFrame.replay && lastFrame.replay.playing ? 'pause' : 'play' });
$('speed').onchange = () => send({ cmd: 'speed', value: Number($('speed').value) });
$('slider').addEventListener('input', () => { dragging = true; send({ cmd: 'seek', t: Number($('slider').value), pause: true }); });
$('slider').addEventListener('change', () => { dragging = false; });

function replayControls(r) {
  $('replay').classList.remove('hidden');
  $('play').textContent = r.playing ? 'pause' : 'play';
  $('slider').max = r.duration;
  if (!dragging) $('slider').value = r.t;
  $('time').textContent = `${r.t.toFixed(3)} / ${r.duration.toFixed(1)} s`;
}

const PHASE_COLOURS = ['#7fb3ff', '#ffb37f', '#9fe39f', '#f59fe3', '#e3e39f', '#9fe3e3', '#c8a2ff'];
function drawTimeline(t) {
  timeline = t;
  const box = $('phases');
  box.innerHTML = '';
  const names = [...new Set(t.phases.map((p) => p.controller))];
  for (const p of t.phases) {
    const d = document.createElement('div');
    d.style.left = `${(100 * p.t0) / t.duration}%`;
    d.style.width = `${(100 * (p.t1 - p.t0)) / t.duration}%`;
    d.style.background = PHASE_COLOURS[names.indexOf(p.controller) % PHASE_COLOURS.length];
    d.textContent = p.controller;
    d.title = `${p.controller}: ${p.t0.toFixed(2)}–${p.t1.toFixed(2)} s`;
    box.appendChild(d);
  }
}

// ---- connection (reconnects by itself: the server or the stack may restart) ----
function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { connected = true; };
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === 'frame') applyFrame(m);
    else if (m.type === 'timeline') drawTimeline(m);
    else if (m.type === 'robot') { if (!m.robot || m.robot.version !== robotVersion) { robotVersion = -2; loadRobot(); } }
  };
  ws.onclose = () => { connected = false; if (lastFrame) panel(lastFrame); setTimeout(connect, 1000); };
}
connect();

function render() {
  renderer.render(scene, camera);
  requestAnimationFrame(render);
}
requestAnimationFrame(render);
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});

// ---- for tests and the screenshot script ----
window.torquelabViewer = {
  applied: () => ({ ...applied, robotVersion }),
  lastFrame: () => lastFrame,
  timeline: () => timeline,
  ready: () => !!robot && robotVersion === (lastFrame && lastFrame.robot_version),
  // Tip position in the base frame as drawn (m).
  tipBase: () => robot.worldToLocal(robot.links[desc.tip_frame].getWorldPosition(new THREE.Vector3())).toArray(),
  arrowVisible: () => !!arrow && arrow.visible,
  contactVisible: () => !!contact && contact.visible,
  // The arm's bounding box on screen, CSS pixels [x0, y0, x1, y1].
  armScreenBox: () => {
    world.updateMatrixWorld(true);
    const b = new THREE.Box3().setFromObject(robot);
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (let i = 0; i < 8; i++) {
      const p = new THREE.Vector3(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y, i & 4 ? b.max.z : b.min.z).project(camera);
      const x = (p.x + 1) / 2 * window.innerWidth, y = (1 - p.y) / 2 * window.innerHeight;
      x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y);
    }
    return [x0, y0, x1, y1];
  },
  setArmVisible: (v) => { robot.visible = v; renderer.render(scene, camera); },
  // Camera position and target in the robot's base frame (m).
  setCamera: (pos, target) => {
    world.updateMatrixWorld(true);
    camera.position.copy(world.localToWorld(new THREE.Vector3(...pos)));
    controls.target.copy(world.localToWorld(new THREE.Vector3(...target)));
    controls.update();
  },
  render: () => renderer.render(scene, camera),
};
