// The 3-D replay of a trajectory (DESIGN.md §12) with three.js: rods, cables coloured by tension, the
// payload, the ground with a grid (or the terrain's surface), the obstacles, the path on the ground, the
// sensors (rod ends sensed touching drawn green, a readout of the base face and the IMU) and a camera that
// follows the robot. A Player drives one or more replays (side by side) on one clock.
import * as THREE from 'three';

const UP = new THREE.Vector3(0, 1, 0);
const tensionLow = new THREE.Color('#3b82f6');
const tensionHigh = new THREE.Color('#ef4444');
const slack = new THREE.Color('#9ca3af');
const nodeColour = '#111827';
const touchingColour = '#16a34a';

// The centre of mass of a frame's nodes, as [x, y, z].
export function centroid(frame) {
  const c = [0, 0, 0];
  for (const n of frame.nodes) { c[0] += n[0]; c[1] += n[1]; c[2] += n[2]; }
  return c.map((v) => v / frame.nodes.length);
}

// The horizontal distance of each frame's centroid from the first's.
export function distances(trajectory) {
  const c0 = centroid(trajectory.frames[0]);
  return trajectory.frames.map((f) => {
    const c = centroid(f);
    return Math.hypot(c[0] - c0[0], c[1] - c0[1]);
  });
}

// The terrain's height at (x, y) [m] from the trajectory's terrain (sim::TerrainJson): the one height
// function of sim/terrain.h, peak_m sum cos(kx x + ky y + phase_rad).
export function terrainHeight(terrain, x, y) {
  let sum = 0;
  for (const w of terrain.waves) sum += Math.cos(w.k_rad_per_m[0] * x + w.k_rad_per_m[1] * y + w.phase_rad);
  return terrain.peak_m * sum;
}

// The terrain's surface as the physics has it, around the frames' centroids (margin m on every side,
// within the terrain's extent): the height at every grid point (cell_m apart from -extent_m, the samples
// of the Bullet height field) and each grid square split into two triangles along the same diagonal as
// Bullet's, from (i, j + 1) to (i + 1, j). A wider region takes every second, fourth, ... grid line so
// that the mesh stays within maxVertices.
export function terrainGeometry(terrain, centroids, margin = 40, maxVertices = 250000) {
  const n = terrain.samples_per_side;
  const coordinate = (i) => terrain.cell_m * (i - (n - 1) / 2);
  const index = (v) => Math.min(n - 1, Math.max(0, Math.round(v / terrain.cell_m + (n - 1) / 2)));
  let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
  for (const c of centroids) { x0 = Math.min(x0, c[0]); x1 = Math.max(x1, c[0]); y0 = Math.min(y0, c[1]); y1 = Math.max(y1, c[1]); }
  const [i0, i1, j0, j1] = [index(x0 - margin), index(x1 + margin), index(y0 - margin), index(y1 + margin)];
  let step = 1;
  while (((i1 - i0) / step + 1) * ((j1 - j0) / step + 1) > maxVertices) step *= 2;
  const is = [];
  for (let i = i0; i <= i1; i += step) is.push(i);
  const js = [];
  for (let j = j0; j <= j1; j += step) js.push(j);
  const positions = new Float32Array(is.length * js.length * 3);
  js.forEach((j, b) => is.forEach((i, a) => {
    const x = coordinate(i), y = coordinate(j);
    positions.set([x, y, terrainHeight(terrain, x, y)], (b * is.length + a) * 3);
  }));
  const indices = [];
  for (let b = 0; b + 1 < js.length; b++) {
    for (let a = 0; a + 1 < is.length; a++) {
      const v = b * is.length + a;
      const [v00, v10, v01, v11] = [v, v + 1, v + is.length, v + is.length + 1];
      indices.push(v00, v10, v01, v10, v11, v01);
    }
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  geometry.setIndex(indices);
  geometry.computeVertexNormals();
  return geometry;
}

// The terrain's colour in the replay.
export const TERRAIN_COLOR = '#b08d57';

export class Replay {
  constructor(container, trajectory, label) {
    this.t = trajectory;
    this.frames = trajectory.frames;
    this.maxTension = Math.max(1e-9, ...this.frames.flatMap((f) => f.tensions_N));
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    this.canvas = this.renderer.domElement;
    container.replaceChildren(this.canvas);
    if (label) container.append(Object.assign(document.createElement('span'), { className: 'label', textContent: label }));
    // The frame's latest sensor reading (docs/model.md, "Sensing").
    this.readout = Object.assign(document.createElement('span'), { className: 'sensors' });
    container.append(this.readout);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color('#dfe6ee');
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, 500);
    this.camera.up.set(0, 0, 1);
    this.azimuth = -Math.PI / 2.6;
    this.elevation = 0.45;
    // The camera stands off by a few robot sizes (the longest rod of the first frame).
    const n0 = this.frames[0].nodes;
    const size = Math.max(0.1, ...trajectory.layout.rods.map(([a, b]) => Math.hypot(n0[a][0] - n0[b][0], n0[a][1] - n0[b][1], n0[a][2] - n0[b][2])));
    this.range = 3.2 * size;
    this.build();
    this.resize();
    this.ro = new ResizeObserver(() => { this.resize(); this.draw(this.lastIndex ?? 0); });
    this.ro.observe(container);
    this.dragging(container);
  }

  build() {
    const s = this.scene;
    s.add(new THREE.HemisphereLight('#ffffff', '#8a9099', 2.2));
    const sun = new THREE.DirectionalLight('#ffffff', 1.6);
    sun.position.set(3, -4, 8);
    s.add(sun);
    // The ground (z = 0) with a 0.5 m grid, large enough for a long roll; with terrain, its surface around
    // the path instead, above a plain ground below its lowest point.
    const extent = 200;
    const terrain = this.t.terrain;
    this.centroids = this.frames.map(centroid);
    const ground = new THREE.Mesh(new THREE.PlaneGeometry(extent, extent), new THREE.MeshLambertMaterial({ color: '#eef1f4' }));
    s.add(ground);
    if (terrain) {
      ground.position.z = -terrain.peak_m * terrain.waves.length - 0.05;
      this.terrainMesh = new THREE.Mesh(terrainGeometry(terrain, this.centroids),
        new THREE.MeshLambertMaterial({ color: TERRAIN_COLOR, side: THREE.DoubleSide }));
      this.terrainMesh.name = 'terrain';
      s.add(this.terrainMesh);
    } else {
      const grid = new THREE.GridHelper(extent, extent * 2, '#b8c0ca', '#d3d9e0');
      grid.rotation.x = Math.PI / 2;
      grid.position.z = 0.001;
      s.add(grid);
    }
    const layout = this.t.layout;
    const rodRadius = layout.rod_radius_m || 0.01;
    const rodMaterial = new THREE.MeshStandardMaterial({ color: '#374151', roughness: 0.5, metalness: 0.3 });
    this.rods = layout.rods.map(() => {
      const m = new THREE.Mesh(new THREE.CylinderGeometry(rodRadius * 1.5, rodRadius * 1.5, 1, 12), rodMaterial);
      s.add(m);
      return m;
    });
    // Cables and payload cables as line segments with per-vertex colours.
    const n = layout.cables.length;
    this.cableGeometry = new THREE.BufferGeometry();
    this.cableGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(n * 6), 3));
    this.cableGeometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(n * 6), 3));
    // Their vertices move every frame while three.js keeps the bounding sphere of the first: without this
    // the cables vanish (culled) once the robot has rolled out of view of its start.
    const cables = new THREE.LineSegments(this.cableGeometry, new THREE.LineBasicMaterial({ vertexColors: true, linewidth: 2 }));
    cables.frustumCulled = false;
    s.add(cables);
    const pc = (layout.payload_cables || []).length;
    this.payloadCableGeometry = new THREE.BufferGeometry();
    this.payloadCableGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(pc * 6), 3));
    const payloadCables = new THREE.LineSegments(this.payloadCableGeometry, new THREE.LineBasicMaterial({ color: '#a16207' }));
    payloadCables.frustumCulled = false;
    s.add(payloadCables);
    this.payload = new THREE.Mesh(new THREE.SphereGeometry(layout.payload_radius_m || 0.05, 20, 14),
      new THREE.MeshStandardMaterial({ color: '#f59e0b', roughness: 0.4 }));
    s.add(this.payload);
    // Node markers.
    this.nodes = this.frames[0].nodes.map(() => {
      const m = new THREE.Mesh(new THREE.SphereGeometry(rodRadius * 2.5, 10, 8), new THREE.MeshStandardMaterial({ color: nodeColour }));
      s.add(m);
      return m;
    });
    for (const o of this.t.obstacles || []) {
      const m = new THREE.Mesh(new THREE.SphereGeometry(o.radius_m, 24, 16), new THREE.MeshStandardMaterial({ color: '#7c3aed', transparent: true, opacity: 0.75 }));
      m.position.set(...o.center_m);
      s.add(m);
    }
    // The path of the centroid on the ground (or just above the terrain), drawn up to the current frame.
    const path = new Float32Array(this.frames.length * 3);
    this.centroids.forEach((c, i) => path.set([c[0], c[1], (terrain ? terrainHeight(terrain, c[0], c[1]) + 0.02 : 0) + 0.003], i * 3));
    this.pathGeometry = new THREE.BufferGeometry();
    this.pathGeometry.setAttribute('position', new THREE.BufferAttribute(path, 3));
    s.add(new THREE.Line(this.pathGeometry, new THREE.LineBasicMaterial({ color: '#dc2626' })));
  }

  dragging(el) {
    let last = null;
    el.addEventListener('pointerdown', (e) => { last = [e.clientX, e.clientY]; el.setPointerCapture(e.pointerId); });
    el.addEventListener('pointerup', () => { last = null; });
    el.addEventListener('pointermove', (e) => {
      if (!last) return;
      this.azimuth -= (e.clientX - last[0]) * 0.01;
      this.elevation = Math.min(1.45, Math.max(0.05, this.elevation + (e.clientY - last[1]) * 0.01));
      last = [e.clientX, e.clientY];
      this.draw(this.lastIndex ?? 0);
    });
    el.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.range = Math.min(400, Math.max(0.05, this.range * Math.exp(e.deltaY * 0.001)));
      this.draw(this.lastIndex ?? 0);
    }, { passive: false });
  }

  resize() {
    const w = Math.max(200, this.container.clientWidth);
    const hgt = Math.max(200, this.container.clientHeight);
    this.renderer.setSize(w, hgt, false);
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
  }

  // Draws frame `i` (a fractional index blends two frames).
  draw(i) {
    const k = Math.max(0, Math.min(this.frames.length - 1, Math.floor(i)));
    const next = Math.min(this.frames.length - 1, k + 1);
    const a = i - k;
    this.lastIndex = i;
    const f0 = this.frames[k];
    const f1 = this.frames[next];
    const node = (j) => new THREE.Vector3(
      f0.nodes[j][0] + (f1.nodes[j][0] - f0.nodes[j][0]) * a,
      f0.nodes[j][1] + (f1.nodes[j][1] - f0.nodes[j][1]) * a,
      f0.nodes[j][2] + (f1.nodes[j][2] - f0.nodes[j][2]) * a);
    const p = this.frames[0].nodes.map((_, j) => node(j));
    p.forEach((v, j) => this.nodes[j].position.copy(v));
    const sensed = f0.sensors;
    if (sensed) {
      const touching = new Set(sensed.contacts);
      this.nodes.forEach((m, j) => m.material.color.set(touching.has(j) ? touchingColour : nodeColour));
      const w = Math.hypot(...sensed.rate_rad_s);
      this.readout.textContent = `base face ${sensed.base_face} · ${touching.size} ends touching · ${w.toFixed(2)} rad/s`;
    }
    this.t.layout.rods.forEach(([x, y], r) => {
      const mid = p[x].clone().add(p[y]).multiplyScalar(0.5);
      const dir = p[y].clone().sub(p[x]);
      const m = this.rods[r];
      m.position.copy(mid);
      m.scale.set(1, dir.length(), 1);
      m.quaternion.setFromUnitVectors(UP, dir.normalize());
    });
    const pos = this.cableGeometry.attributes.position.array;
    const col = this.cableGeometry.attributes.color.array;
    const c = new THREE.Color();
    this.t.layout.cables.forEach(([x, y], j) => {
      pos.set([p[x].x, p[x].y, p[x].z, p[y].x, p[y].y, p[y].z], j * 6);
      const tension = f0.tensions_N[j];
      if (tension <= 1e-9) c.copy(slack); else c.lerpColors(tensionLow, tensionHigh, Math.min(1, tension / this.maxTension));
      col.set([c.r, c.g, c.b, c.r, c.g, c.b], j * 6);
    });
    this.cableGeometry.attributes.position.needsUpdate = true;
    this.cableGeometry.attributes.color.needsUpdate = true;
    const pl = f0.payload.map((v, d) => v + (f1.payload[d] - v) * a);
    this.payload.position.set(...pl);
    const ppos = this.payloadCableGeometry.attributes.position.array;
    (this.t.layout.payload_cables || []).forEach(([x], j) => ppos.set([p[x].x, p[x].y, p[x].z, ...pl], j * 6));
    this.payloadCableGeometry.attributes.position.needsUpdate = true;
    this.pathGeometry.setDrawRange(0, k + 1);
    // Follow the centroid.
    const target = new THREE.Vector3(...this.centroids[k]);
    
    const ce = Math.cos(this.elevation);
    this.camera.position.set(target.x + this.range * ce * Math.cos(this.azimuth), target.y + this.range * ce * Math.sin(this.azimuth),
      target.z + this.range * Math.sin(this.elevation));
    this.camera.lookAt(target);
    this.renderer.render(this.scene, this.camera);
  }

  dispose() {
    this.ro.disconnect();
    if (this.terrainMesh) this.terrainMesh.geometry.dispose();
    this.renderer.dispose();
  }
}

// One clock for one or more replays: play / pause / seek / speed; `onTick(t_s)` after each drawn frame.
export class Player {
  constructor(replays, onTick) {
    this.replays = replays;
    this.onTick = onTick;
    const f = replays[0].frames;
    this.fps = replays[0].t.fps;
    this.t0 = f[0].t_s;
    this.duration = f[f.length - 1].t_s - this.t0;
    this.time = 0;
    this.speed = 1;
    this.playing = false;
    this.drawn = 0;  // frames drawn, for the frame-rate figure (tests/browser/replay_fps.mjs)
    this.render();
  }

  render() {
    const i = this.time * this.fps;
    for (const r of this.replays) r.draw(Math.min(i, r.frames.length - 1));
    this.drawn += 1;
    this.onTick?.(this.t0 + this.time);
  }

  play() {
    if (this.playing) return;
    if (this.time >= this.duration) this.time = 0;
    this.playing = true;
    let last = performance.now();
    const step = (now) => {
      if (!this.playing) return;
      this.time = Math.min(this.duration, this.time + ((now - last) / 1000) * this.speed);
      last = now;
      this.render();
      if (this.time >= this.duration) { this.playing = false; this.onEnd?.(); return; }
      this.raf = requestAnimationFrame(step);
    };
    this.raf = requestAnimationFrame(step);
  }

  pause() { this.playing = false; cancelAnimationFrame(this.raf); }
  seek(t) { this.time = Math.max(0, Math.min(this.duration, t)); this.render(); }
  dispose() { this.pause(); for (const r of this.replays) r.dispose(); }
}
