// The 3D dancer view (anywidget front end of workbench.widgets.view.DancerView).
//
// The kernel sends the engine's frames (50 fps) a few at a time as one binary `frames` value: for each
// frame, Float32 values
//   [index, P, ghost (0/1), K (targets), F (filters),
//    dancer P×3, ghost P×3 (if ghost), box 8 (centre x y z, rotation w x y z, length; NaN: no box), targets K×3, levels F]
// in cm, +Y up, relative to the root. Messages arrive in bursts, so the page plays the frames out on its
// own clock, `delay` ms behind their arrival, at 50 per second (a jitter buffer for motion); each
// animation frame draws the frame due then. `drawn` counts distinct frames drawn, the figure the browser
// tests hold to ≥ 45 per second.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const HEADER = 5;

const FRAME_MS = 20;

function parseFrames(view) {
  const buffer = view.buffer.slice(view.byteOffset, view.byteOffset + view.byteLength);
  const a = new Float32Array(buffer);
  const frames = [];
  let at = 0;
  const take = (n) => a.subarray(at, (at += n));
  while (at + HEADER <= a.length) {
    const [index, P, ghost, K, F] = take(HEADER);
    frames.push({ index, dancer: take(P * 3), ghost: ghost ? take(P * 3) : null,
                  box: take(8), targets: take(K * 3), levels: take(F) });
  }
  return frames;
}

function stick(bones, colour, opacity) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(bones.length * 3), 3));
  const material = new THREE.LineBasicMaterial({ color: colour, transparent: opacity < 1, opacity });
  const lines = new THREE.LineSegments(geometry, material);
  lines.frustumCulled = false;
  return lines;
}

function setStick(lines, bones, points) {
  const out = lines.geometry.attributes.position.array;
  for (let k = 0; k < bones.length; k++) {
    const p = bones[k] * 3;
    out[k * 3] = points[p];
    out[k * 3 + 1] = points[p + 1];
    out[k * 3 + 2] = points[p + 2];
  }
  lines.geometry.attributes.position.needsUpdate = true;
}

function joints(count, colour, radius) {
  const mesh = new THREE.InstancedMesh(new THREE.SphereGeometry(radius, 8, 6),
    new THREE.MeshStandardMaterial({ color: colour }), count);
  mesh.frustumCulled = false;
  return mesh;
}

function render({ model, el }) {
  const aspect = model.get("width") / model.get("height"); // the view keeps this shape at any width
  const bones = model.get("bones"); // flat pairs of point indices: child, parent, child, parent, ...
  const nPoints = model.get("n_points");
  const filters = model.get("filters"); // flat F×3
  const nFilters = filters.length / 3;

  // The view takes the width its container gives it (a cell, a page, a column beside the panels), at
  // most `max_height` of the window tall, and keeps its aspect; the canvas is centred in that box.
  const root = document.createElement("div");
  root.className = "workbench-view";
  root.style.cssText = "position:relative;width:100%;min-width:0";
  const status = document.createElement("div");
  status.className = "workbench-view-status";
  status.style.cssText = "position:absolute;left:6px;top:4px;font:11px monospace;color:#555;pointer-events:none";
  const renderer = new THREE.WebGLRenderer({ antialias: false });
  renderer.setClearColor(0xf4f4f0);
  const canvas = renderer.domElement;
  canvas.style.cssText = "display:block;margin:0 auto";
  const stage = document.createElement("div");
  stage.style.cssText = "position:relative;width:100%";
  stage.append(canvas, status);
  const bar = document.createElement("div");
  bar.style.cssText = "display:flex;gap:8px;align-items:center;font:12px sans-serif;color:#444;padding:2px 0";
  const resetCamera = document.createElement("button");
  resetCamera.className = "workbench-camera-reset";
  resetCamera.textContent = "reset camera";
  resetCamera.title = "Turn the camera back to where it started: drag in the view to orbit, scroll to zoom.";
  const hint = document.createElement("span");
  hint.textContent = "drag to turn the camera, scroll to zoom";
  bar.append(resetCamera, hint);
  root.append(stage, bar);
  el.append(root);
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x888877, 2.0));
  const camera = new THREE.PerspectiveCamera(45, aspect, 1, 5000);
  const controls = new OrbitControls(camera, canvas);
  const homeCamera = () => {
    camera.position.set(...model.get("camera"));
    controls.target.set(0, 0, 0);
    controls.update();
  };
  homeCamera();
  const fit = () => {
    const width = root.clientWidth;
    if (width < 10) return; // not laid out yet
    const height = Math.round(Math.min(width / aspect, window.innerHeight * model.get("max_height")));
    // at most 640 x 480 drawn pixels, scaled up to the box: a computer without a GPU draws every pixel itself
    const ratio = Math.min(window.devicePixelRatio || 1, 2, Math.sqrt((640 * 480) / (height * aspect * height)));
    renderer.setPixelRatio(ratio);
    renderer.setSize(Math.round(height * aspect), height);
    renderer.render(scene, camera);
  };
  const resized = new ResizeObserver(fit);
  resized.observe(root);
  window.addEventListener("resize", fit);
  resetCamera.addEventListener("click", () => { homeCamera(); renderer.render(scene, camera); });

  const floor = new THREE.GridHelper(400, 16, 0x999999, 0xcccccc);
  floor.position.y = model.get("floor_y");
  scene.add(floor);

  const dancer = stick(bones, 0x1a1a1a, 1);
  const dancerJoints = joints(nPoints, 0x333333, 2.2);
  const ghost = stick(bones, 0x6d8fb3, 0.45);
  ghost.position.set(...model.get("ghost_offset"));
  scene.add(dancer, dancerJoints, ghost);

  const red = new THREE.MeshStandardMaterial({ color: 0xd62020 });
  const box = new THREE.Mesh(new THREE.BoxGeometry(1, 1, 1), red);
  const thick = model.get("box_thickness");
  box.visible = false;
  scene.add(box);
  const targets = [];

  const lights = joints(nFilters, 0xffffff, 3.0);
  const matrix = new THREE.Matrix4();
  for (let i = 0; i < nFilters; i++) {
    matrix.makeTranslation(filters[i * 3], filters[i * 3 + 1], filters[i * 3 + 2]);
    lights.setMatrixAt(i, matrix);
  }
  const dim = new THREE.Color(0x8aa0b8), lit = new THREE.Color(0xffb000), colour = new THREE.Color();
  const setLevels = (levels) => {
    for (let i = 0; i < nFilters; i++) lights.setColorAt(i, colour.copy(dim).lerp(lit, Math.min(1, levels[i] || 0)));
    if (lights.instanceColor) lights.instanceColor.needsUpdate = true;
  };
  setLevels(new Float32Array(nFilters));
  scene.add(lights);

  const stats = { received: 0, drawn: 0, skipped: 0, last: -1, started: performance.now() };
  (window.__workbench_views = window.__workbench_views || []).push(stats);
  const queue = [];
  const delay = model.get("delay_ms");
  let anchor = null; // {index, time}: when frame `index` is due; the others follow every 20 ms

  const apply = (f) => {
    setStick(dancer, bones, f.dancer);
    for (let p = 0; p < nPoints; p++) {
      matrix.makeTranslation(f.dancer[p * 3], f.dancer[p * 3 + 1], f.dancer[p * 3 + 2]);
      dancerJoints.setMatrixAt(p, matrix);
    }
    dancerJoints.instanceMatrix.needsUpdate = true;
    ghost.visible = f.ghost !== null;
    if (f.ghost) setStick(ghost, bones, f.ghost);
    box.visible = !Number.isNaN(f.box[0]);
    if (box.visible) {
      box.position.set(f.box[0], f.box[1], f.box[2]);
      box.quaternion.set(f.box[4], f.box[5], f.box[6], f.box[3]); // three.js takes x, y, z, w
      box.scale.set(f.box[7], thick, thick);
    }
    const k = f.targets.length / 3;
    while (targets.length < k) {
      const ball = new THREE.Mesh(new THREE.SphereGeometry(5, 16, 12), red);
      targets.push(ball);
      scene.add(ball);
    }
    targets.forEach((ball, i) => {
      ball.visible = i < k;
      if (ball.visible) ball.position.set(f.targets[i * 3], f.targets[i * 3 + 1], f.targets[i * 3 + 2]);
    });
    setLevels(f.levels);
  };

  const onFrames = () => {
    const view = model.get("frames");
    if (!view || view.byteLength < HEADER * 4) return;
    const now = performance.now();
    for (const f of parseFrames(view)) {
      const due = anchor && anchor.time + (f.index - anchor.index) * FRAME_MS;
      // (re)start the clock on the first frame, after a gap, a jump, or when it has drifted too far
      if (!anchor || due < now - 4 * FRAME_MS || due > now + delay + 10 * FRAME_MS) anchor = { index: f.index, time: now + delay };
      queue.push(f);
      stats.received++;
    }
  };
  model.on("change:frames", onFrames);
  onFrames(); // a view opened on a running workbench starts from the newest frames

  let raf = 0, lastReport = performance.now();
  const loop = () => {
    raf = requestAnimationFrame(loop);
    const now = performance.now();
    let due = null;
    while (queue.length && anchor.time + (queue[0].index - anchor.index) * FRAME_MS <= now) {
      if (due) stats.skipped++; // two frames due within one animation frame: the older is not drawn
      due = queue.shift();
    }
    if (due) {
      apply(due);
      stats.last = due.index;
      stats.pose = due.dancer; // the positions drawn last, for tests and benchmarks
      stats.drawn++;
      renderer.render(scene, camera);
    }
    if (now - lastReport > 1000) {
      const rate = (stats.drawn - (stats.drawnAtReport || 0)) / ((now - lastReport) / 1000);
      stats.drawnAtReport = stats.drawn;
      stats.rate = rate;
      status.textContent = `${rate.toFixed(0)} frames/s`;
      root.dataset.framesDrawn = String(stats.drawn);
      lastReport = now;
    }
  };
  controls.addEventListener("change", () => renderer.render(scene, camera));
  fit();
  loop();

  return () => {
    cancelAnimationFrame(raf);
    resized.disconnect();
    window.removeEventListener("resize", fit);
    model.off("change:frames", onFrames);
    controls.dispose();
    renderer.dispose();
    const all = window.__workbench_views;
    all.splice(all.indexOf(stats), 1);
  };
}

export default { render };
