// The 3D dancer view (anywidget front end of workbench.widgets.view.DancerView).
//
// The kernel sends the engine's frames (50 fps) a few at a time as one binary `frames` value: for each
// frame, Float32 values
//   [index, P, ghost (0/1), K (targets), F (filters), S (strikes), held (joint or −1), trail (point or −1),
//    dancer P×3, ghost P×3 (if ghost), box 8 (centre x y z, rotation w x y z, length; NaN: no box),
//    targets K×4 (point, x y z), lights F (0..1), strikes S×2 (filter, the point that struck it)]
// in cm, +Y up, relative to the root. Messages arrive in bursts, so the page plays the frames out on its
// own clock, at 50 per second, the frame that came latest of the last second between `delay` / 2 and
// `delay` ms before its turn (a jitter buffer for motion); each animation frame draws the frame due then.
// `drawn` counts distinct frames drawn, the figure the browser tests hold to ≥ 45 per second. Drags and
// clicks in the view go back as messages (js/hands.js); the figure is js/figure.js, the filters, trail
// and controls js/marks.js, the framing js/camera.js.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { PRESETS, frame, inView } from "./camera.js";
import { Body, LIGHT, Shadow, Stick } from "./figure.js";
import { attachHands } from "./hands.js";
import { Controls3D, Filters, Glows, Region, Trail } from "./marks.js";

const HEADER = 8;
const FRAME_MS = 20;
const X = new THREE.Vector3(1, 0, 0);

// Stage mode: the view (and, in a Workbench, the sound and a strip of the main controls) full screen.
const STAGE_CSS = `
.workbench-stage-strip { display: none !important; }
.workbench-stage:fullscreen { background: #fff; padding: 8px; box-sizing: border-box; display: flex; flex-direction: column; gap: 4px; }
.workbench-stage:fullscreen .workbench-stage-strip { display: flex !important; }
.workbench-stage:fullscreen > .workbench-view-host { flex: 1 1 0 !important; min-height: 0; }
.workbench-view.staged { height: 100%; display: flex; flex-direction: column; background: #fff; }
.workbench-view.staged > .workbench-view-stage { flex: 1 1 0; min-height: 0; overflow: hidden; }
.workbench-view.staged .workbench-view-bar { font-size: 15px; }
.workbench-view-bar button { font: inherit; padding: 1px 7px; }
`;

function parseFrames(view) {
  const buffer = view.buffer.slice(view.byteOffset, view.byteOffset + view.byteLength);
  const a = new Float32Array(buffer);
  const frames = [];
  let at = 0;
  const take = (n) => a.subarray(at, (at += n));
  while (at + HEADER <= a.length) {
    const [index, P, ghost, K, F, S, held, trail] = take(HEADER);
    frames.push({ index, held, trail, dancer: take(P * 3), ghost: ghost ? take(P * 3) : null,
                  box: take(8), targets: take(K * 4), levels: take(F), strikes: take(S * 2) });
  }
  return frames;
}

function button(text, title, className) {
  const b = document.createElement("button");
  b.textContent = text;
  b.title = title;
  b.className = className;
  return b;
}

function toggle(text, title, className, checked) {
  const label = document.createElement("label");
  label.title = title;
  label.className = className;
  const box = document.createElement("input");
  box.type = "checkbox";
  box.checked = checked;
  label.append(box, " " + text);
  return [label, box];
}

function draw(model, el) {
  const aspect = model.get("width") / model.get("height"); // the view keeps this shape at any width
  const bones = model.get("bones"); // flat pairs of point indices: child, parent, child, parent, ...
  const radii = model.get("radii");
  const filterPositions = model.get("filters"); // flat F×3
  const ghostOffset = model.get("ghost_offset");
  if (!document.getElementById("workbench-view-css")) {
    const style = document.createElement("style");
    style.id = "workbench-view-css";
    style.textContent = STAGE_CSS;
    document.head.append(style);
  }

  // The view takes the width its container gives it (a cell, a page, a column beside the panels), at
  // most `max_height` of the window tall, and keeps its aspect; the canvas is centred in that box. Text
  // and buttons are in the bar under it: nothing lies over the canvas that could catch a finger.
  const root = document.createElement("div");
  root.className = "workbench-view";
  root.style.cssText = "position:relative;width:100%;min-width:0";
  const status = document.createElement("div");
  status.className = "workbench-view-status";
  status.style.cssText = "position:absolute;left:6px;top:4px;font:11px monospace;color:#555;pointer-events:none";
  const renderer = new THREE.WebGLRenderer({ antialias: false });
  renderer.setClearColor(0xf4f4f0);
  const canvas = renderer.domElement;
  canvas.style.cssText = "display:block;margin:0 auto;touch-action:none";
  const stage = document.createElement("div");
  stage.className = "workbench-view-stage";
  stage.style.cssText = "position:relative;width:100%";
  stage.append(canvas, status);
  const bar = document.createElement("div");
  bar.className = "workbench-view-bar";
  bar.style.cssText = "display:flex;flex-wrap:wrap;gap:4px 8px;align-items:center;font:12px sans-serif;color:#444;padding:3px 0";
  const hint = document.createElement("div");
  hint.className = "workbench-view-hint";
  hint.style.cssText = "flex:1 1 100%;min-height:1.3em";
  const presets = ["front", "side", "top", "orbit"].map((name) => button(name,
    name === "orbit" ? "Circle slowly around the dancer." : `Look at the dancer from the ${name === "top" ? "top" : name}, framing everything.`,
    `workbench-camera-${name}`));
  const resetCamera = button("reset camera", "Turn the camera back to where it started: drag in the view to orbit, scroll to zoom.", "workbench-camera-reset");
  const stageButton = button("stage (full screen)", "The view full screen, for a projector, with a strip of the main controls; Esc leaves.", "workbench-stage-button");
  const [trailLabel, trailBox] = toggle("trail", "Show where the controlled joint went over the last second.", "workbench-trail", model.get("trail"));
  const [simpleLabel, simpleBox] = toggle("stick figure", "Draw the plain stick figure (lighter for a slow computer).", "workbench-simple", model.get("simple"));
  const [regionLabel, regionBox] = toggle("where it can reach", "Show, as faint dots, everywhere the reaching joint was in the recording: a target among them it gets to.",
    "workbench-region", model.get("show_region"));
  bar.append(hint, ...presets, resetCamera, stageButton, trailLabel, simpleLabel, regionLabel);
  root.append(stage, bar);
  el.append(root);

  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(LIGHT.sky, LIGHT.ground, LIGHT.hemisphere));
  const sun = new THREE.DirectionalLight(0xffffff, LIGHT.sun);
  sun.position.fromArray(LIGHT.from);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, aspect, 1, 5000);

  const floorY = model.get("floor_y");
  const floor = new THREE.GridHelper(400, 16, 0x999999, 0xcccccc);
  floor.position.y = floorY;
  scene.add(floor);

  const shape = { bones, radii, head: model.get("head") };
  const body = new Body({ ...shape, colour: 0x2f5f98 });
  const shadow = new Shadow(radii, floorY);
  const ghostBody = new Body({ ...shape, colour: 0x86a3c8, opacity: 0.35, detail: 0.6 });
  const ghostShadow = new Shadow(radii, floorY);
  const stick = new Stick(bones, model.get("n_points"), 0x1a1a1a);
  const ghostStick = new Stick(bones, model.get("n_points"), 0x6d8fb3, 0.45);
  for (const ghost of [ghostBody.group, ghostStick.group]) ghost.position.fromArray(ghostOffset);
  const filters = new Filters(filterPositions);
  const glows = new Glows(radii);
  const trail = new Trail();
  const region = new Region();
  scene.add(body.group, shadow.mesh, ghostBody.group, ghostShadow.mesh, stick.group, ghostStick.group, filters.dots.points, glows.dots.points,
            trail.dots.points, region.dots.points);
  const marks = new Controls3D(scene, model.get("box_thickness"));
  const showModes = () => {
    const simple = model.get("simple");
    body.group.visible = shadow.mesh.visible = !simple;
    stick.group.visible = simple;
    trail.dots.points.visible = model.get("trail");
    simpleBox.checked = simple;
    trailBox.checked = model.get("trail");
    regionBox.checked = model.get("show_region");
    region.dots.points.visible = model.get("show_region") && region.point >= 0 && region.point === view.reaching;
  };

  const stats = { received: 0, drawn: 0, skipped: 0, late: 0, last: -1, started: performance.now(), sent: 0, strikes: 0,
                  project: (xyz) => toScreen(new THREE.Vector3(...xyz)) }; // where a point (cm) is on the canvas now
  (window.__workbench_views = window.__workbench_views || []).push(stats);
  let dirty = true;
  // what hands.js reads and sets: the drawn pose, the controls, the drags' overrides
  const view = { points: null, marks, region, labels: model.get("labels"), holds: model.get("holds"), held: -1, reaching: -1,
                 moved: null, aim: null, stats, changed: () => { dirty = true; } };
  let noteUntil = 0;
  const say = (text) => { if (performance.now() > noteUntil) hint.textContent = text; };
  const note = (text) => { hint.textContent = text; noteUntil = performance.now() + 5000; };
  const send = (message) => model.send(message);
  const hands = attachHands({ canvas, camera, view, send, say }); // before the camera's controls: a grab stops them
  const controls = new OrbitControls(camera, canvas);
  controls.autoRotateSpeed = 1.0; // a turn a minute

  // camera: "home" (the `camera` direction), a preset, "orbit", or "free" once the user turned it; all
  // but free keep the framing when the view is resized or a target leaves what is framed
  const staticBounds = new THREE.Box3(new THREE.Vector3(...model.get("bounds").slice(0, 3)), new THREE.Vector3(...model.get("bounds").slice(3)));
  const framed = staticBounds.clone();
  let mode = "home";
  const setCamera = (name) => {
    mode = name;
    framed.copy(staticBounds);
    for (const ball of marks.balls) if (ball.visible) framed.expandByPoint(ball.position);
    const direction = name === "orbit" ? camera.position.clone().sub(controls.target).toArray() : PRESETS[name] || model.get("camera");
    frame(camera, controls, framed, direction, name === "orbit");
    controls.autoRotate = name === "orbit";
    dirty = true;
  };
  let turning = false; // the user is turning or zooming the camera (a click on a joint is not)
  controls.addEventListener("start", () => { turning = true; });
  controls.addEventListener("end", () => { turning = false; });
  controls.addEventListener("change", () => { dirty = true; if (turning && mode !== "orbit") mode = "free"; });
  presets.forEach((b, i) => b.addEventListener("click", () => setCamera(["front", "side", "top", "orbit"][i])));
  resetCamera.addEventListener("click", () => setCamera("home"));

  // the canvas's size on the page (CSS pixels), as `fit` set it: read there, not from the page at every
  // frame, where reading it makes the browser lay the page out again whenever a panel has changed
  let shown = [0, 0];
  const staged = () => document.fullscreenElement !== null && document.fullscreenElement.contains(root);
  const fit = () => {
    root.classList.toggle("staged", staged());
    stageButton.textContent = staged() ? "leave stage" : "stage (full screen)";
    let width, height;
    if (staged()) {
      width = stage.clientWidth;
      height = stage.clientHeight;
    } else {
      height = Math.round(Math.min(root.clientWidth / aspect, window.innerHeight * model.get("max_height")));
      width = Math.round(height * aspect);
    }
    if (width < 10 || height < 10) return; // not laid out yet
    // at most 640 x 480 drawn pixels, scaled up to the box: a computer without a GPU draws every pixel itself
    renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2, Math.sqrt((640 * 480) / (width * height))));
    renderer.setSize(width, height);
    shown = [width, height];
    for (const sprites of [body, ghostBody, filters.dots, glows.dots, trail.dots, region.dots]) sprites.fit(height * renderer.getPixelRatio(), camera.fov);
    camera.aspect = width / height;
    camera.updateProjectionMatrix();
    if (mode !== "free") setCamera(mode);
    dirty = true;
  };
  const resized = new ResizeObserver(fit);
  resized.observe(root);
  window.addEventListener("resize", fit);
  document.addEventListener("fullscreenchange", fit);
  stageButton.addEventListener("click", () => {
    if (staged()) document.exitFullscreen();
    else (root.closest(".workbench-stage") || root).requestFullscreen().catch((e) => note(`no full screen here: ${e.message}`));
  });
  trailBox.addEventListener("change", () => { model.set("trail", trailBox.checked); model.save_changes(); });
  simpleBox.addEventListener("change", () => { model.set("simple", simpleBox.checked); model.save_changes(); });
  regionBox.addEventListener("change", () => { model.set("show_region", regionBox.checked); model.save_changes(); });
  const onModes = () => { showModes(); dirty = true; };
  const onRegion = () => { // the reaching joint's recorded positions, sent when another joint starts reaching
    const data = model.get("region");
    const floats = data && data.byteLength >= 4 ? new Float32Array(data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength)) : new Float32Array([-1]);
    region.set(floats[0], floats.subarray(1));
    stats.region = { point: region.point, count: (floats.length - 1) / 3, points: Array.from(region.points) };
    onModes();
  };
  const onMessage = (message) => { if (message.kind === "note") note(message.text); };
  model.on("change:simple", onModes);
  model.on("change:trail", onModes);
  model.on("change:show_region", onModes);
  model.on("change:region", onRegion);
  model.on("msg:custom", onMessage);
  onRegion();

  const queue = [];
  const delay = model.get("delay_ms");
  let anchor = null; // {index, time}: when frame `index` is due; the others follow every 20 ms
  // The jitter buffer's cushion: the least that a frame of the last second waited between its arrival and
  // its turn. Left alone it only grows (a burst after a stall, the two clocks drifting apart) and the dancer
  // answers ever later; too small, frames come after their turn and are drawn out of step. So it is held
  // between `delay` / 2 and `delay`: the frames play 5 % faster (1 ms a frame) while it is more, 5 % slower
  // while it is less.
  const arrivals = []; // [index, arrival time] of the last 50 frames
  const cushion = () => Math.min(...arrivals.map(([index, at]) => anchor.time + (index - anchor.index) * FRAME_MS - at));
  let glowing = 0;
  const toScreen = (p) => {
    const q = p.clone().project(camera);
    return [(q.x + 1) / 2 * shown[0], (1 - q.y) / 2 * shown[1]];
  };

  // where each target went, on its way: [time, x, y, z] of the first target when it arrived in a frame and
  // when that frame was drawn, and of its joint when drawn, each time it moved (benchmarks/camera_latency.py
  // times the camera's chain to the ball and to the hand)
  const moves = (log, place, now) => {
    const last = log[log.length - 1];
    if (place && (!last || Math.hypot(place[0] - last[1], place[1] - last[2], place[2] - last[3]) > 0.5)) {
      log.push([now, ...place]);
      if (log.length > 3000) log.shift();
    }
  };
  const firstTarget = (f) => (f.targets.length >= 4 ? f.targets.subarray(1, 4) : null);
  const itsJoint = (f) => (f.targets.length >= 4 ? f.dancer.subarray(f.targets[0] * 3, f.targets[0] * 3 + 3) : null);
  stats.arrived = [];
  stats.shown = [];
  stats.jointShown = [];

  const apply = (f, now) => {
    moves(stats.shown, firstTarget(f), now);
    moves(stats.jointShown, itsJoint(f), now);
    view.points = f.dancer;
    if (model.get("simple")) stick.update(f.dancer);
    else { body.update(f.dancer); shadow.update(f.dancer); }
    const ghosted = f.ghost !== null;
    ghostBody.group.visible = ghostShadow.mesh.visible = ghosted && !model.get("simple");
    ghostStick.group.visible = ghosted && model.get("simple");
    if (ghosted) {
      if (model.get("simple")) ghostStick.update(f.ghost);
      else { ghostBody.update(f.ghost); ghostShadow.update(f.ghost, ghostOffset); }
    }
    view.held = f.held;
    const reaching = f.targets.length ? f.targets[f.targets.length - 4] : -1;
    if (reaching !== view.reaching) { view.reaching = reaching; showModes(); }
    const dragging = hands.dragging();
    const { moved, aim } = view;
    if (moved && !dragging) { // dropped: until the engine's frames show the target there
      const i = Array.from({ length: f.targets.length / 4 }, (_, k) => k).find((k) => f.targets[k * 4] === moved.point);
      const there = i !== undefined && moved.position.distanceTo(new THREE.Vector3(...f.targets.subarray(i * 4 + 1, i * 4 + 4))) < 0.5;
      if (there || i === undefined || now > moved.until) view.moved = null;
    }
    marks.setBox(f.box, aim && aim.joint === f.held ? aim.direction : null, f.held >= 0 ? radii[f.held] : 0);
    const boxDirection = Number.isNaN(f.box[0]) ? null : X.clone().applyQuaternion(new THREE.Quaternion(f.box[4], f.box[5], f.box[6], f.box[3]));
    if (aim && !dragging && (aim.joint !== f.held || now > aim.until || (boxDirection && boxDirection.angleTo(aim.direction) < 0.05))) view.aim = null;
    marks.setTargets(f.targets, view.moved);
    filters.set(f.levels);
    for (let s = 0; s < f.strikes.length; s += 2) glows.strike(f.strikes[s + 1], now);
    stats.strikes += f.strikes.length / 2;
    glowing = stats.glowing = glows.update(f.dancer, now);
    trail.add(f.trail, f.dancer);
    if (mode !== "free" && !dragging && marks.balls.some((b) => b.visible && !framed.containsPoint(b.position))) setCamera(mode);
    // what the tests read: the pose drawn and where things are on the canvas (CSS pixels)
    stats.pose = f.dancer;
    stats.held = f.held;
    stats.targets = Array.from(f.targets);
    stats.boxDirection = boxDirection && boxDirection.toArray();
    stats.lit = f.levels.reduce((n, level) => n + (level > 0.3), 0);
    stats.trail = model.get("trail") ? trail.count : 0;
    stats.screen = {
      points: Array.from({ length: f.dancer.length / 3 }, (_, p) => toScreen(new THREE.Vector3().fromArray(f.dancer, p * 3))),
      targets: marks.balls.filter((b) => b.visible).map((b) => [b.userData.point, ...toScreen(b.position)]),
      ring: marks.ring.visible ? toScreen(marks.ring.position) : null,
    };
  };

  const onFrames = () => {
    const data = model.get("frames");
    if (!data || data.byteLength < HEADER * 4) return;
    const now = performance.now();
    const frames = parseFrames(data);
    for (const f of frames) {
      const due = anchor && anchor.time + (f.index - anchor.index) * FRAME_MS;
      // (re)start the clock on the first frame, after a gap, a jump, or when it has drifted too far
      if (!anchor || due < now - 4 * FRAME_MS || due > now + delay + 10 * FRAME_MS) anchor = { index: f.index, time: now + delay };
      else if (due < now) stats.late++; // came after its turn: drawn at once, a little out of step
      queue.push(f);
      arrivals.push([f.index, now]);
      if (arrivals.length > 50) arrivals.shift();
      stats.received++;
      stats.targetsReceived = Array.from(f.targets); // the engine's targets as the kernel sent them last
      moves(stats.arrived, firstTarget(f), now);
    }
    if (!frames.length) return;
    stats.cushion = cushion();
    if (stats.cushion > delay) anchor.time -= frames.length;
    else if (stats.cushion < delay / 2) anchor.time += frames.length;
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
      apply(due, now);
      stats.last = due.index;
      stats.drawn++;
      dirty = true;
    } else if (glowing && view.points) {
      glowing = stats.glowing = glows.update(view.points, now);
      dirty = true;
    }
    if (controls.autoRotate) controls.update();
    if (dirty) {
      renderer.render(scene, camera);
      dirty = false;
      stats.mode = mode;
      stats.inView = inView(camera, framed);
      stats.camera = { position: camera.position.toArray(), direction: camera.getWorldDirection(new THREE.Vector3()).toArray() };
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
  setCamera("home");
  fit();
  loop();

  return () => {
    cancelAnimationFrame(raf);
    resized.disconnect();
    window.removeEventListener("resize", fit);
    document.removeEventListener("fullscreenchange", fit);
    model.off("change:frames", onFrames);
    model.off("change:simple", onModes);
    model.off("change:trail", onModes);
    model.off("change:show_region", onModes);
    model.off("change:region", onRegion);
    model.off("msg:custom", onMessage);
    hands.dispose();
    controls.dispose();
    renderer.dispose();
    const all = window.__workbench_views;
    all.splice(all.indexOf(stats), 1);
  };
}

// Another dancer (Play in "your own dancer") comes to this same widget, whose code the page has loaded
// once: a change of `dancer` draws the figure, its marks and its camera anew for the new skeleton.
function render({ model, el }) {
  let dispose = draw(model, el);
  const redraw = () => {
    dispose();
    el.replaceChildren();
    dispose = draw(model, el);
  };
  model.on("change:dancer", redraw);
  return () => {
    model.off("change:dancer", redraw);
    dispose();
  };
}

export default { render };
