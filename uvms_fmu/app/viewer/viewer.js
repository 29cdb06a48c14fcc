// uvms view: the page script (uvms_fmu/app/view.py inlines it into the generated HTML).
// Scene in NED (x north, y east, z down), camera up = -z. Data: base64 float64 blocks per result
// (t, pos, eul, q, thr, wrench, ref, contact, tip), geometry from the package's data files.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const T_MODULE = performance.now();
const DATA = JSON.parse(document.getElementById('uvms-data').textContent);
const T_PARSED = performance.now();
const API = { ready: false, timing: {}, errors: [] };
window.uvmsView = API;

// ------------------------------------------------------------------------------ maths
function f64(b64) {
  const bin = atob(b64);
  const u8 = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) u8[i] = bin.charCodeAt(i);
  return new Float64Array(u8.buffer);
}
// ZYX Euler angles -> R_nb, row-major (rotations.euler_to_rot, eq. 2.6)
function eulerToRot(phi, th, psi) {
  const cf = Math.cos(phi), sf = Math.sin(phi), ct = Math.cos(th), st = Math.sin(th), cp = Math.cos(psi), sp = Math.sin(psi);
  return [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st,
          sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf,
          -st, ct * sf, ct * cf];
}
// ZYX Euler angles -> unit quaternion [eta, eps1, eps2, eps3], eta >= 0 (rotations.euler_to_quat)
function eulerToQuat(phi, th, psi) {
  const cr = Math.cos(phi / 2), sr = Math.sin(phi / 2), cp = Math.cos(th / 2), sp = Math.sin(th / 2), cy = Math.cos(psi / 2), sy = Math.sin(psi / 2);
  const q = [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy];
  return q[0] >= 0 ? q : q.map((x) => -x);
}
function mv3(R, v) { return [R[0] * v[0] + R[1] * v[1] + R[2] * v[2], R[3] * v[0] + R[4] * v[1] + R[5] * v[2], R[6] * v[0] + R[7] * v[1] + R[8] * v[2]]; }
function mm3(A, B) {
  const C = new Array(9);
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
  return C;
}
function add3(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
function sub3(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function dot3(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function cross3(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function scale3(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
function unit3(a) { const n = Math.hypot(a[0], a[1], a[2]); return n > 0 ? scale3(a, 1 / n) : a; }
function wrapPi(a) { return a - 2 * Math.PI * Math.round(a / (2 * Math.PI)); }
// A_i = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha), 4x4 row-major (eq. 4.2-4.4)
function dhTransform(alpha, a, d, theta) {
  const ct = Math.cos(theta), st = Math.sin(theta), ca = Math.cos(alpha), sa = Math.sin(alpha);
  return [ct, -st * ca, st * sa, a * ct, st, ct * ca, -ct * sa, a * st, 0, sa, ca, d, 0, 0, 0, 1];
}
function mm4(A, B) {
  const C = new Array(16);
  for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) {
    let s = 0;
    for (let k = 0; k < 4; k++) s += A[4 * i + k] * B[4 * k + j];
    C[4 * i + j] = s;
  }
  return C;
}
// T_0^i = A_1 ... A_i, i = 0..6, with theta_i = q_i + offset_i (eq. 4.5-4.6, Table 4.1)
function forwardKinematics(dh, q) {
  const T = [[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]];
  for (let i = 0; i < 6; i++) T.push(mm4(T[i], dhTransform(dh.alpha[i], dh.a[i], dh.d[i], q[i] + dh.offset[i])));
  return T;
}
function origin4(T) { return [T[3], T[7], T[11]]; }
function rot4(T) { return [T[0], T[1], T[2], T[4], T[5], T[6], T[8], T[9], T[10]]; }
function flat3(M) { return [M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8]]; }

// ------------------------------------------------------------------------------ one result
class Run {
  constructor(r, k) {
    this.k = k;
    this.label = r.label;
    this.notes = r.notes;
    this.scene = r.scene;
    this.g = r.scene.geometry;
    this.b = {};
    for (const [key, blk] of Object.entries(r.blocks)) this.b[key] = { cols: blk.cols, data: f64(blk.data) };
    this.t = this.b.t.data;
    this.n = this.t.length;
    this.R_b0 = flat3(this.g.mount.R_b0.flat());
    this.r_b0 = this.g.mount.r;
  }
  get t0() { return this.t[0]; }
  get t1() { return this.t[this.n - 1]; }
  has(key) { return key in this.b; }
  // rows i, j = i + 1 and weight w of time t (clamped to the result's span); w = 0 at a row
  locate(t) {
    const T = this.t, n = this.n;
    if (!(t > T[0])) return { i: 0, j: 0, w: 0 };
    if (t >= T[n - 1]) return { i: n - 1, j: n - 1, w: 0 };
    let lo = 0, hi = n - 1;
    while (hi - lo > 1) { const m = (lo + hi) >> 1; if (T[m] <= t) lo = m; else hi = m; }
    const w = (t - T[lo]) / (T[hi] - T[lo]);
    return w === 0 ? { i: lo, j: lo, w: 0 } : { i: lo, j: hi, w };
  }
  // the row values of a block at time t; angle columns interpolated along the short way
  value(key, t, angles = null) {
    const blk = this.b[key];
    if (!blk) return null;
    const c = blk.cols, d = blk.data, { i, j, w } = this.locate(t);
    const out = new Array(c);
    for (let m = 0; m < c; m++) {
      const a = d[i * c + m];
      if (w === 0) { out[m] = a; continue; }
      const b = d[j * c + m];
      out[m] = angles && angles(m) ? a + w * wrapPi(b - a) : a + w * (b - a);
    }
    return out;
  }
  pose(t) {
    const p = this.value('pos', t), e = this.value('eul', t, () => true);
    return { p, e, R: eulerToRot(e[0], e[1], e[2]) };
  }
  q(t) { return this.value('q', t); }
  // the arm's frames in NED: T (frame 0 -> i), the frame-6 origin and rotation in NED
  arm(t, pose) {
    const q = this.q(t);
    if (!q) return null;
    const T = forwardKinematics(this.g.dh, q);
    const o6 = origin4(T[6]);
    const ee = add3(pose.p, mv3(pose.R, add3(this.r_b0, mv3(this.R_b0, o6))));
    const R_n6 = mm3(pose.R, mm3(this.R_b0, rot4(T[6])));
    return { q, T, ee, R_n6 };
  }
  state(t) {
    const tc = Math.min(Math.max(t, this.t0), this.t1);
    const pose = this.pose(tc), arm = this.arm(tc, pose), loc = this.locate(tc);
    return {
      t: tc,
      row: loc.w === 0 ? loc.i : null,
      vehicle: { position: pose.p, euler: pose.e, quaternion: eulerToQuat(pose.e[0], pose.e[1], pose.e[2]) },
      ee_position: arm ? arm.ee : null,
      q: arm ? arm.q : null,
      thrust: this.value('thr', tc),
      wrench: this.value('wrench', tc),
      reference: this.value('ref', tc, (m) => m >= 3),
    };
  }
}

// ------------------------------------------------------------------------------ drawing helpers
const Y = new THREE.Vector3(0, 1, 0), Z = new THREE.Vector3(0, 0, 1);
function v3(a) { return new THREE.Vector3(a[0], a[1], a[2]); }
function setMatrix(obj, R, p) {
  obj.matrixAutoUpdate = false;
  obj.matrix.set(R[0], R[1], R[2], p[0], R[3], R[4], R[5], p[1], R[6], R[7], R[8], p[2], 0, 0, 0, 1);
  obj.matrixWorldNeedsUpdate = true;
}
function cylinder(radius, color, opacity = 1) {
  const m = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, 1, 20), new THREE.MeshLambertMaterial({ color, transparent: opacity < 1, opacity }));
  return m;
}
// a unit-height cylinder (axis y) stretched from a to b
function setSegment(mesh, a, b) {
  const A = v3(a), B = v3(b), d = B.clone().sub(A), L = d.length();
  mesh.visible = L > 1e-9;
  if (!mesh.visible) return;
  mesh.position.copy(A).addScaledVector(d, 0.5);
  mesh.quaternion.setFromUnitVectors(Y, d.normalize());
  mesh.scale.set(1, L, 1);
}
function boxEdges(min, max, color, opacity = 1) {
  const size = sub3(max, min), c = scale3(add3(min, max), 0.5);
  const e = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(size[0], size[1], size[2])), new THREE.LineBasicMaterial({ color, transparent: opacity < 1, opacity }));
  e.position.set(c[0], c[1], c[2]);
  return e;
}
function arrow(color) {
  const a = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 1, color, 0.12, 0.07);
  a.visible = false;
  return a;
}
function setArrow(a, origin, vec, scale) {
  const L = Math.hypot(vec[0], vec[1], vec[2]) * scale;
  a.visible = L > 1e-4;
  if (!a.visible) return;
  a.position.set(origin[0], origin[1], origin[2]);
  a.setDirection(v3(vec).normalize());
  a.setLength(L, Math.min(0.15, 0.3 * L), Math.min(0.08, 0.15 * L));
}

// a renderer, antialiased unless WebGL runs in software (SwiftShader, llvmpipe: headless browsers),
// where multisampling triples the time of a frame
function makeRenderer() {
  const plain = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  const gl = plain.getContext(), ext = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
  if (/swiftshader|llvmpipe|software/i.test(name)) return plain;
  plain.dispose();
  plain.forceContextLoss();
  return new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
}

// ------------------------------------------------------------------------------ one scene
class View {
  constructor(run, parent) {
    this.run = run;
    const g = run.g;
    this.el = document.createElement('div');
    this.el.className = 'scene';
    parent.appendChild(this.el);
    this.renderer = makeRenderer();
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.el.appendChild(this.renderer.domElement);
    for (const [cls, text] of [['label', run.label], ['notes', run.notes.join('\n')], ['readout', '']]) {
      const d = document.createElement('div');
      d.className = cls; d.textContent = text; this.el.appendChild(d);
      this[cls] = d;
    }
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x0b2030);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 500);
    this.camera.up.set(0, 0, -1); // NED: up is -z
    const start = run.pose(run.t0);
    // from port, slightly ahead and above: the arm (mounted at the bow, swinging to port) in front
    this.camera.position.set(start.p[0] + 2.2, start.p[1] - 5.8, start.p[2] - 2.4);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(start.p[0] + 0.9, start.p[1], start.p[2] + 0.2);
    this.controls.update();
    this.controls.addEventListener('change', () => this.render());
    this.follow = true;
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(-3, -2, -10);
    this.scene.add(sun);
    this.buildWorld(start);
    this.buildVehicle(g);
    if (run.has('ref')) this.buildGhost(g);
  }

  buildWorld(start) {
    const run = this.run, sc = run.scene;
    // NED axes at the origin
    const axes = new THREE.Group();
    [[1, 0, 0, 0xe04040, 'N'], [0, 1, 0, 0x40c040, 'E'], [0, 0, 1, 0x4080ff, 'D']].forEach(([x, y, z, c, s]) => {
      axes.add(new THREE.ArrowHelper(new THREE.Vector3(x, y, z), new THREE.Vector3(), 1, c, 0.18, 0.09));
      this.addLabel(s, '#' + c.toString(16).padStart(6, '0'), [1.2 * x, 1.2 * y, 1.2 * z]);
    });
    this.scene.add(axes);
    // seabed grid round the track
    const P = run.b.pos.data;
    let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
    for (let i = 0; i < run.n; i++) for (let m = 0; m < 2; m++) { lo[m] = Math.min(lo[m], P[3 * i + m]); hi[m] = Math.max(hi[m], P[3 * i + m]); }
    const size = 2 * Math.ceil(Math.max(10, hi[0] - lo[0] + 8, hi[1] - lo[1] + 8) / 2);
    const pts = [];
    for (let k = 0; k <= size; k++) {
      const u = k - size / 2;
      pts.push(u, -size / 2, 0, u, size / 2, 0, -size / 2, u, 0, size / 2, u, 0);
    }
    const gg = new THREE.BufferGeometry();
    gg.setAttribute('position', new THREE.Float32BufferAttribute(pts, 3));
    const grid = new THREE.LineSegments(gg, new THREE.LineBasicMaterial({ color: 0x3c5a6a }));
    grid.position.set(Math.round((lo[0] + hi[0]) / 2), Math.round((lo[1] + hi[1]) / 2), sc.grid_depth);
    this.scene.add(grid);
    const env = sc.env;
    if (!env) return;
    if (env.seabed) {
      const bed = new THREE.Mesh(new THREE.PlaneGeometry(size, size), new THREE.MeshLambertMaterial({ color: 0x8a7550, transparent: true, opacity: 0.45, side: THREE.DoubleSide, depthWrite: false }));
      bed.position.set(grid.position.x, grid.position.y, env.seabed_depth + 1e-3);
      this.scene.add(bed);
    }
    if (env.panel) {
      const n = unit3(env.panel_normal), p0 = start.p;
      const c = sub3(p0, scale3(n, dot3(sub3(p0, env.panel_point), n))); // nearest point to the start
      const panel = new THREE.Mesh(new THREE.PlaneGeometry(env.panel_size[0], env.panel_size[1]), new THREE.MeshLambertMaterial({ color: 0x9aa4ad, transparent: true, opacity: 0.55, side: THREE.DoubleSide, depthWrite: false }));
      panel.position.set(c[0], c[1], c[2]);
      panel.quaternion.setFromUnitVectors(Z, v3(n));
      this.scene.add(panel);
      const edge = new THREE.LineSegments(new THREE.EdgesGeometry(panel.geometry), new THREE.LineBasicMaterial({ color: 0xd0d8e0 }));
      edge.position.copy(panel.position); edge.quaternion.copy(panel.quaternion);
      this.scene.add(edge);
      this.panelCentre = c;
      if (env.valve) this.buildValve(env, n, c);
    }
  }

  buildValve(env, n, c) {
    const run = this.run, a = scale3(n, -1); // the valve's axis points into the panel
    let at = c;
    if (run.has('contact') && run.has('tip')) {
      const F = run.b.contact.data, tip = run.b.tip.data;
      for (let i = 0; i < run.n; i++) if (F[2 * i + 1] > 0) { at = [tip[3 * i], tip[3 * i + 1], tip[3 * i + 2]]; break; }
      at = sub3(at, scale3(n, dot3(sub3(at, env.panel_point), n)));
    }
    const key = unit3(sub3(env.valve_key, scale3(a, dot3(env.valve_key, a))));
    const wheel = new THREE.Mesh(new THREE.TorusGeometry(env.valve_radius, 0.012, 10, 40), new THREE.MeshLambertMaterial({ color: 0xc03030 }));
    wheel.position.set(at[0], at[1], at[2]);
    wheel.quaternion.setFromUnitVectors(Z, v3(a));
    this.scene.add(wheel);
    this.valveBar = cylinder(0.012, 0xffd040);
    this.scene.add(this.valveBar);
    this.valve = { at, a, key, r: env.valve_radius };
    // the row of the latest contact with the panel at or before each row: the key turns with the
    // tool while it touches and stays where it was left
    const last = new Int32Array(run.n);
    let j = -1;
    for (let i = 0; i < run.n; i++) {
      if (run.has('contact') && run.b.contact.data[2 * i + 1] > 0) j = i;
      last[i] = j;
    }
    this.valve.lastContact = last;
  }

  // the key's angle at row i (physics/intervention/contact.py valve_angle: about the axis from the
  // key direction to the tool's x_6 projected on the valve's plane), 0 before the first contact
  valveAngle(i) {
    const run = this.run, v = this.valve, j = v.lastContact[i];
    if (j < 0) return 0;
    const t = run.t[j], arm = run.arm(t, run.pose(t));
    if (!arm) return 0;
    const x6 = [arm.R_n6[0], arm.R_n6[3], arm.R_n6[6]];
    const xp = sub3(x6, scale3(v.a, dot3(x6, v.a)));
    return Math.atan2(dot3(v.a, cross3(v.key, xp)), dot3(v.key, xp));
  }

  buildVehicle(g) {
    const run = this.run;
    this.vehicle = new THREE.Group();
    this.scene.add(this.vehicle);
    const h = g.hull, size = sub3(h.max, h.min), c = scale3(add3(h.min, h.max), 0.5);
    const hull = new THREE.Mesh(new THREE.BoxGeometry(size[0], size[1], size[2]), new THREE.MeshLambertMaterial({ color: 0xe8b83a, transparent: true, opacity: 0.28, depthWrite: false, side: THREE.DoubleSide }));
    hull.position.set(c[0], c[1], c[2]);
    this.vehicle.add(hull);
    this.vehicle.add(boxEdges(h.min, h.max, 0xffd86a));
    const co = new THREE.Mesh(new THREE.SphereGeometry(0.035, 16, 12), new THREE.MeshBasicMaterial({ color: 0xffffff }));
    this.vehicle.add(co); // CO, the body frame's origin
    [[1, 0, 0, 0xff7070], [0, 1, 0, 0x70ff70], [0, 0, 1, 0x70a0ff]].forEach(([x, y, z, col]) => this.vehicle.add(new THREE.ArrowHelper(new THREE.Vector3(x, y, z), new THREE.Vector3(), 0.5, col, 0.08, 0.05)));
    // thrusters (Tables 1.3-1.4) and their force arrows
    const th = g.thrusters;
    this.thrustArrows = [];
    th.positions.forEach((r, i) => {
      const duct = cylinder(th.radius, 0x404a55);
      const d = th.directions[i];
      setSegment(duct, sub3(r, scale3(d, 0.07)), add3(r, scale3(d, 0.07)));
      this.vehicle.add(duct);
      const a = arrow(0xff9a20);
      this.vehicle.add(a);
      this.thrustArrows.push(a);
    });
    this.wrenchArrow = arrow(0xff40ff);
    this.vehicle.add(this.wrenchArrow);
    // the arm: frame 0 placed by the mount, links as cylinders between the DH frame origins
    this.armGroup = new THREE.Group();
    setMatrix(this.armGroup, run.R_b0, run.r_b0);
    this.vehicle.add(this.armGroup);
    if (!run.has('q')) return;
    const D = g.link_diameter;
    this.links = [], this.joints = [];
    for (let i = 0; i < 6; i++) {
      const l = cylinder(D / 2, 0xd8dde2);
      this.armGroup.add(l); this.links.push(l);
      const j = cylinder(0.6 * D, 0x3a6ea5);
      this.armGroup.add(j); this.joints.push(j);
    }
    const base = cylinder(0.7 * D, 0x2a4e75);
    setSegment(base, [0, 0, -0.08], [0, 0, 0]);
    this.armGroup.add(base);
    this.gripper = new THREE.Group();
    const gm = new THREE.MeshLambertMaterial({ color: 0x9a9a9a });
    const gr = g.gripper, w = 0.018;
    const palm = new THREE.Mesh(new THREE.BoxGeometry(0.05, gr.opening + 2 * w, 0.03), gm);
    this.gripper.add(palm);
    for (const s of [-1, 1]) {
      const jaw = new THREE.Mesh(new THREE.BoxGeometry(0.03, w, gr.length), gm);
      jaw.position.set(0, s * (gr.opening / 2 + w / 2), gr.length / 2);
      this.gripper.add(jaw);
    }
    this.armGroup.add(this.gripper);
    const pl = run.scene.payload;
    if (pl) {
      this.payload = new THREE.Mesh(new THREE.SphereGeometry(pl.radius, 24, 16), new THREE.MeshLambertMaterial({ color: 0x30c0a0 }));
      this.scene.add(this.payload);
      const at = (t) => { const a = run.arm(t, run.pose(t)); return add3(a.ee, mv3(a.R_n6, pl.com_6)); };
      this.payloadRest = [at(Math.max(run.t0, Math.min(pl.t_grasp, run.t1))), at(Math.max(run.t0, Math.min(pl.t_release, run.t1)))];
    }
  }

  buildGhost(g) {
    this.ghost = new THREE.Group();
    this.ghost.add(boxEdges(g.hull.min, g.hull.max, 0x60e0ff));
    const co = new THREE.Mesh(new THREE.SphereGeometry(0.03, 12, 8), new THREE.MeshBasicMaterial({ color: 0x60e0ff }));
    this.ghost.add(co);
    this.scene.add(this.ghost);
  }

  update(t) {
    const run = this.run, g = run.g;
    const tc = Math.min(Math.max(t, run.t0), run.t1);
    const pose = run.pose(tc);
    setMatrix(this.vehicle, pose.R, pose.p);
    if (this.follow && this.lastTarget) {
      const d = sub3(pose.p, this.lastTarget);
      this.camera.position.add(v3(d));
      this.controls.target.add(v3(d));
      this.controls.update();
    }
    this.lastTarget = pose.p;
    const thr = run.value('thr', tc);
    this.thrustArrows.forEach((a, i) => {
      if (!thr) { a.visible = false; return; }
      setArrow(a, g.thrusters.positions[i], scale3(g.thrusters.directions[i], thr[i]), g.thrusters.arrow_scale);
    });
    const w = run.value('wrench', tc);
    if (w) setArrow(this.wrenchArrow, [0, 0, 0], [w[0], w[1], w[2]], g.wrench_arrow_scale);
    const ref = run.value('ref', tc, (m) => m >= 3);
    if (ref && this.ghost) setMatrix(this.ghost, eulerToRot(ref[3], ref[4], ref[5]), [ref[0], ref[1], ref[2]]);
    let arm = null;
    if (this.links) {
      arm = run.arm(tc, pose);
      const T = arm.T, hs = g.housing, D = g.link_diameter;
      for (let i = 0; i < 6; i++) {
        setSegment(this.links[i], origin4(T[i]), origin4(T[i + 1]));
        const o = origin4(T[i]), z = [T[i][2], T[i][6], T[i][10]], L = hs[i] > 0 ? hs[i] : 1.3 * D;
        setSegment(this.joints[i], sub3(o, scale3(z, L / 2)), add3(o, scale3(z, L / 2)));
      }
      const R6 = rot4(T[6]);
      setMatrix(this.gripper, R6, origin4(T[6]));
      if (this.payload) {
        const pl = run.scene.payload;
        const held = tc >= pl.t_grasp && tc < pl.t_release;
        const p = held ? add3(arm.ee, mv3(arm.R_n6, pl.com_6)) : this.payloadRest[tc < pl.t_grasp ? 0 : 1];
        this.payload.position.set(p[0], p[1], p[2]);
      }
    }
    if (this.valve) {
      const { i } = run.locate(tc), v = this.valve;
      const ang = this.valveAngle(i), b = cross3(v.a, v.key);
      const dir = add3(scale3(v.key, Math.cos(ang)), scale3(b, Math.sin(ang)));
      setSegment(this.valveBar, sub3(v.at, scale3(dir, v.r)), add3(v.at, scale3(dir, v.r)));
    }
    const s = run.state(tc), d = 180 / Math.PI;
    this.readout.textContent =
      `N ${s.vehicle.position[0].toFixed(3)}  E ${s.vehicle.position[1].toFixed(3)}  D ${s.vehicle.position[2].toFixed(3)} m\n` +
      `roll ${(s.vehicle.euler[0] * d).toFixed(2)}  pitch ${(s.vehicle.euler[1] * d).toFixed(2)}  yaw ${(s.vehicle.euler[2] * d).toFixed(2)} deg` +
      (thr ? `\nthrust ${thr.map((x) => x.toFixed(0)).join(' ')} N` : '');
  }

  resize() {
    const w = Math.max(10, this.el.clientWidth), h = Math.max(10, this.el.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    // at least 45 deg horizontally, so that a narrow pane (two results side by side) shows the arm too
    const fov = 2 * Math.atan(Math.tan(Math.PI / 8) / this.camera.aspect) * 180 / Math.PI;
    this.camera.fov = Math.min(65, Math.max(45, fov));
    this.camera.updateProjectionMatrix();
  }

  // a text label at a fixed NED point, an HTML element placed at its projection (no texture, no shader)
  addLabel(text, color, at) {
    const d = document.createElement('div');
    d.className = 'axis-label'; d.textContent = text; d.style.color = color;
    this.el.appendChild(d);
    (this.labels ||= []).push({ d, at: new THREE.Vector3(at[0], at[1], at[2]) });
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    const w = this.el.clientWidth, h = this.el.clientHeight;
    for (const { d, at } of this.labels || []) {
      const p = at.clone().project(this.camera);
      d.style.display = p.z < 1 && Math.abs(p.x) < 1.2 && Math.abs(p.y) < 1.2 ? '' : 'none';
      d.style.transform = `translate(${((p.x + 1) / 2 * w).toFixed(1)}px, ${((1 - p.y) / 2 * h).toFixed(1)}px) translate(-50%, -50%)`;
    }
  }

  // what is drawn now, in NED (for the tests): arrow lengths, panel, valve, payload, ghost
  info() {
    this.scene.updateMatrixWorld(true);
    const world = (o) => { const v = new THREE.Vector3(); o.getWorldPosition(v); return [v.x, v.y, v.z]; };
    const arrowInfo = (a) => ({ visible: a.visible, length: a.visible ? a.line.scale.y + a.cone.scale.y : 0, origin: world(a) });
    const run = this.run;
    return {
      thrust_arrows: this.thrustArrows.map(arrowInfo),
      wrench_arrow: arrowInfo(this.wrenchArrow),
      panel_centre: this.panelCentre || null,
      valve: this.valve ? { at: this.valve.at, angle: this.valveAngle(run.locate(window.uvmsView.time()).i) } : null,
      payload: this.payload ? world(this.payload) : null,
      ghost: this.ghost ? world(this.ghost) : null,
      gripper: this.gripper ? world(this.gripper) : null,
      grid_depth: run.scene.grid_depth,
      links: this.links ? this.links.length : 0,
    };
  }

  // page-pixel box of the arm (frame origins and gripper), for screenshots of where it moved
  armBox() {
    if (!this.links) return null;
    this.scene.updateMatrixWorld(true);
    const rect = this.renderer.domElement.getBoundingClientRect();
    const pts = [];
    this.links.concat([this.gripper]).forEach((m) => {
      const box = new THREE.Box3().setFromObject(m);
      for (let c = 0; c < 8; c++) pts.push(new THREE.Vector3(c & 1 ? box.max.x : box.min.x, c & 2 ? box.max.y : box.min.y, c & 4 ? box.max.z : box.min.z));
    });
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const p of pts) {
      p.project(this.camera);
      const x = rect.left + (p.x + 1) / 2 * rect.width, y = rect.top + (1 - p.y) / 2 * rect.height;
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
    return { x: x0, y: y0, width: x1 - x0, height: y1 - y0 };
  }
}

// ------------------------------------------------------------------------------ plots
const COLOURS = ['#ff6b6b', '#51cf66', '#4dabf7', '#fcc419', '#cc5de8', '#ff922b', '#20c997'];
class Plot {
  constructor(def, runs, parent, span) {
    this.def = def; this.runs = runs; this.span = span;
    this.lines = def.lines.filter(([key]) => runs.some((r) => r.has(key)));
    this.ok = this.lines.length > 0;
    if (!this.ok) return;
    this.el = document.createElement('div');
    this.el.className = 'plot';
    this.canvas = document.createElement('canvas');
    this.el.appendChild(this.canvas);
    parent.appendChild(this.el);
    let lo = Infinity, hi = -Infinity;
    for (const r of runs) for (const [key, col, , s] of this.lines) {
      if (!r.has(key)) continue;
      const b = r.b[key];
      for (let i = 0; i < r.n; i++) { const v = b.data[i * b.cols + col] * s; if (v < lo) lo = v; if (v > hi) hi = v; }
    }
    if (!(hi > lo)) { const m = isFinite(lo) ? lo : 0; lo = m - 1; hi = m + 1; }
    const pad = 0.06 * (hi - lo);
    this.lo = lo - pad; this.hi = hi + pad;
  }
  layout() {
    if (!this.ok) return;
    const dpr = window.devicePixelRatio || 1, w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    this.w = w; this.h = h;
    this.canvas.width = Math.round(w * dpr); this.canvas.height = Math.round(h * dpr);
    this.cache = document.createElement('canvas');
    this.cache.width = this.canvas.width; this.cache.height = this.canvas.height;
    const g = this.cache.getContext('2d');
    g.scale(dpr, dpr);
    g.font = '12px sans-serif';
    const titleW = g.measureText(`${this.def.title} (${this.def.unit})`).width;
    g.font = '10px sans-serif';
    const legendW = this.lines.reduce((s, [, , l]) => s + g.measureText(l).width + 8, 0);
    this.legendY = 46 + titleW + 12 + legendW > w - 8 ? 16 : 3; // the legend on a line of its own when it does not fit
    this.box = { x: 46, y: this.legendY > 3 ? 30 : 18, w: w - 54, h: h - (this.legendY > 3 ? 48 : 36) };
    this.drawStatic(g);
  }
  X(t) { const [a, b] = this.span; return this.box.x + (b > a ? (t - a) / (b - a) : 0) * this.box.w; }
  Y(v) { return this.box.y + (1 - (v - this.lo) / (this.hi - this.lo)) * this.box.h; }
  drawStatic(g) {
    const B = this.box;
    g.fillStyle = '#141c25'; g.fillRect(0, 0, this.w, this.h);
    g.strokeStyle = '#33414f'; g.lineWidth = 1; g.strokeRect(B.x, B.y, B.w, B.h);
    g.fillStyle = '#c8d4e0'; g.font = '12px sans-serif'; g.textBaseline = 'top';
    g.fillText(`${this.def.title} (${this.def.unit})`, B.x, 2);
    g.font = '10px sans-serif'; g.fillStyle = '#8fa0b0'; g.textBaseline = 'middle'; g.textAlign = 'right';
    for (const v of niceTicks(this.lo, this.hi, 4)) {
      const y = this.Y(v);
      g.fillText(fmt(v), B.x - 4, y);
      g.strokeStyle = '#222d38'; g.beginPath(); g.moveTo(B.x, y); g.lineTo(B.x + B.w, y); g.stroke();
    }
    g.textAlign = 'center'; g.textBaseline = 'top';
    for (const t of niceTicks(this.span[0], this.span[1], 6)) g.fillText(fmt(t), this.X(t), B.y + B.h + 3);
    g.save(); g.beginPath(); g.rect(B.x, B.y, B.w, B.h); g.clip();
    this.runs.forEach((r, k) => {
      g.setLineDash(k ? [5, 3] : []);
      this.lines.forEach(([key, col, , s], m) => {
        if (!r.has(key)) return;
        const b = r.b[key], step = Math.max(1, Math.floor(r.n / (2 * B.w)));
        g.strokeStyle = COLOURS[m % COLOURS.length]; g.lineWidth = 1.2; g.beginPath();
        for (let i = 0; i < r.n; i += step) { const x = this.X(r.t[i]), y = this.Y(b.data[i * b.cols + col] * s); i ? g.lineTo(x, y) : g.moveTo(x, y); }
        const i = r.n - 1; g.lineTo(this.X(r.t[i]), this.Y(b.data[i * b.cols + col] * s));
        g.stroke();
      });
    });
    g.restore();
    g.setLineDash([]);
    g.textAlign = 'left'; g.textBaseline = 'top'; g.font = '10px sans-serif';
    let x = B.x + B.w;
    const labels = this.lines.map(([, , l]) => l).reverse();
    labels.forEach((l, m) => {
      x -= g.measureText(l).width + 8;
      g.fillStyle = COLOURS[(this.lines.length - 1 - m) % COLOURS.length];
      g.fillText(l, x, this.legendY);
    });
  }
  draw(t) {
    if (!this.ok || !this.cache) return;
    const g = this.canvas.getContext('2d'), dpr = window.devicePixelRatio || 1;
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.drawImage(this.cache, 0, 0);
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    const x = this.X(t);
    g.strokeStyle = '#ffffff'; g.lineWidth = 1; g.beginPath(); g.moveTo(x, this.box.y); g.lineTo(x, this.box.y + this.box.h); g.stroke();
    this.runs.forEach((r) => this.lines.forEach(([key, col, , s], m) => {
      const v = r.value(key, t);
      if (!v) return;
      g.fillStyle = COLOURS[m % COLOURS.length];
      g.beginPath(); g.arc(x, this.Y(v[col] * s), 2.5, 0, 2 * Math.PI); g.fill();
    }));
  }
}
function niceTicks(a, b, n) {
  if (!(b > a)) return [a];
  const raw = (b - a) / n, p = Math.pow(10, Math.floor(Math.log10(raw))), f = raw / p;
  const step = (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
  const out = [];
  for (let v = Math.ceil(a / step) * step; v <= b + 1e-9 * step; v += step) out.push(Math.abs(v) < 1e-12 * step ? 0 : v);
  return out;
}
function fmt(v) { const a = Math.abs(v); return a >= 1e4 || (a < 1e-2 && a > 0) ? v.toExponential(1) : +v.toPrecision(4) + ''; }

// ------------------------------------------------------------------------------ the page
function main() {
  const mark = { module_ms: T_MODULE, parsed_ms: T_PARSED };
  const runs = DATA.results.map((r, k) => new Run(r, k));
  mark.decoded_ms = performance.now();
  const tmin = Math.min(...runs.map((r) => r.t0)), tmax = Math.max(...runs.map((r) => r.t1));
  const views = runs.map((r) => new View(r, document.getElementById('scenes')));
  mark.scenes_ms = performance.now();
  if (runs.length > 1) {
    const key = document.createElement('div');
    key.className = 'key';
    key.textContent = runs.map((r, k) => `${k ? 'dashed' : 'solid'}: ${r.label}`).join(' | ');
    document.getElementById('plots').appendChild(key);
  }
  const plots = DATA.plots.map((d) => new Plot(d, runs, document.getElementById('plots'), [tmin, tmax])).filter((p) => p.ok);
  const slider = document.getElementById('slider'), label = document.getElementById('time');
  const play = document.getElementById('play'), speedSel = document.getElementById('speed'), camSel = document.getElementById('camera');
  const N = 10000;
  slider.max = N;
  DATA.speeds.forEach((s) => { const o = document.createElement('option'); o.value = s; o.textContent = `${s}x`; if (s === 1) o.selected = true; speedSel.appendChild(o); });
  let tNow = tmin, playing = false, speed = 1, last = null;
  // frames drawn while playing and the time each took (play() resets them): API.playStats()
  const perf = { frames: 0, draw_ms: 0, draw_max_ms: 0, since: null };

  function draw() {
    views.forEach((v) => { v.update(tNow); v.render(); });
    plots.forEach((p) => p.draw(tNow));
    label.textContent = `t = ${tNow.toFixed(2)} s / ${tmax.toFixed(2)} s`;
  }
  function setTime(t, fromSlider = false) {
    tNow = Math.min(Math.max(Number.isFinite(t) ? t : tmin, tmin), tmax);
    if (!fromSlider) slider.value = tmax > tmin ? Math.round((tNow - tmin) / (tmax - tmin) * N) : 0;
    draw();
  }
  function layout() {
    views.forEach((v) => v.resize());
    mark.resize_ms = performance.now();
    plots.forEach((p) => p.layout());
    mark.plots_ms = performance.now();
    views.forEach((v) => { v.update(tNow); });
    mark.update_ms = performance.now();
    views.forEach((v) => { v.render(); });
    mark.render_ms = performance.now();
    draw();
  }
  function frame(now) {
    if (playing) {
      if (last !== null) {
        let t = tNow + (now - last) / 1000 * speed;
        if (t >= tmax) { t = tmax; setPlaying(false); }
        const d0 = performance.now();
        setTime(t);
        const d = performance.now() - d0;
        perf.frames++; perf.draw_ms += d; perf.draw_max_ms = Math.max(perf.draw_max_ms, d);
      }
      last = now;
      requestAnimationFrame(frame);
    }
  }
  function setPlaying(on) {
    playing = on;
    play.innerHTML = on ? '&#10074;&#10074;' : '&#9654;';
    last = null;
    if (on) {
      Object.assign(perf, { frames: 0, draw_ms: 0, draw_max_ms: 0, since: performance.now() });
      if (tNow >= tmax) setTime(tmin);
      requestAnimationFrame(frame);
    }
  }
  slider.addEventListener('input', () => setTime(tmin + slider.value / N * (tmax - tmin), true));
  play.addEventListener('click', () => setPlaying(!playing));
  speedSel.addEventListener('change', () => { speed = +speedSel.value; });
  camSel.addEventListener('change', () => { views.forEach((v) => { v.follow = camSel.value === 'follow'; }); });
  window.addEventListener('keydown', (e) => { if (e.code === 'Space' && e.target === document.body) { e.preventDefault(); setPlaying(!playing); } });
  window.addEventListener('resize', layout);
  layout();
  mark.first_draw_ms = performance.now();
  setTime(tmin);

  Object.assign(API, {
    range: [tmin, tmax],
    count: runs.length,
    labels: runs.map((r) => r.label),
    setTime(t) { setTime(t === null || t === undefined ? (tmin + tmax) / 2 : +t); return API.state(0); },
    time() { return tNow; },
    state(k = 0) { return runs[k].state(tNow); },
    play() { setPlaying(true); },
    pause() { setPlaying(false); },
    playing() { return playing; },
    playStats() {
      const wall = perf.since === null ? 0 : performance.now() - perf.since;
      return { frames: perf.frames, wall_ms: wall, fps: wall > 0 ? 1000 * perf.frames / wall : 0,
               draw_mean_ms: perf.frames ? perf.draw_ms / perf.frames : 0, draw_max_ms: perf.draw_max_ms };
    },
    setSpeed(s) {
      if (!DATA.speeds.includes(+s)) throw new Error(`speed ${s}: one of ${DATA.speeds.join(', ')}`);
      speed = +s; speedSel.value = String(s);
    },
    setCamera(mode) {
      if (mode !== 'follow' && mode !== 'fixed') throw new Error(`camera ${mode}: 'follow' or 'fixed'`);
      camSel.value = mode; views.forEach((v) => { v.follow = mode === 'follow'; });
    },
    sceneRect(k = 0) { const r = views[k].renderer.domElement.getBoundingClientRect(); return { x: r.left, y: r.top, width: r.width, height: r.height }; },
    armBox(k = 0) { return views[k].armBox(); },
    scene(k = 0) { return views[k].info(); },
    plotTitles() { return plots.map((p) => p.def.title); },
  });
  API.timing = { ...mark, ready_ms: performance.now(), programs: views.map((v) => v.renderer.info.programs.length) };
  API.ready = true;
}

try {
  main();
} catch (e) {
  API.errors.push(String(e && e.stack || e));
  console.error('uvms view:', e);
}
