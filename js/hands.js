// Hands-on control in the view: drag a red ball (a reach target) or the ring at the red box's end (the
// held joint's bone) on a plane facing the camera; click (tap) a joint to take hold of it. Pointer
// events, so a finger works as a mouse does; a grab is found on the screen, within a finger's width.
// What a drag or click asks for goes to the kernel as a message; the engine's answer comes back in the
// frames (and in every panel), so the view shows what the engine really does.
import * as THREE from "three";

const SEND_MS = 40; // at most this often while dragging: the kernel's thread serves the panels too
const CLICK_PX = 6;
const v = new THREE.Vector3(), n = new THREE.Vector3();

// view: { points (drawn, flat P×3), marks (Controls3D), labels, holds, held, reaching, moved, aim, stats }
export function attachHands({ canvas, camera, view, send, say }) {
  const raycaster = new THREE.Raycaster(), plane = new THREE.Plane(), hit = new THREE.Vector3();
  const at = (e) => { const r = canvas.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
  const onScreen = (p) => {
    v.copy(p).project(camera);
    return [(v.x + 1) / 2 * canvas.clientWidth, (1 - v.y) / 2 * canvas.clientHeight];
  };
  const pixels = (p, radius) => { // a world radius at p, in CSS pixels
    const depth = camera.position.distanceTo(p);
    return radius / (depth * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2))) * canvas.clientHeight / 2;
  };

  // what is under (x, y): the nearest grab (a target ball or the ring) within a finger's width of it,
  // else the nearest joint
  const pick = (x, y) => {
    const { marks, points, labels } = view;
    const grabs = marks.balls.filter((ball) => ball.visible)
      .map((ball) => ({ kind: "target", point: ball.userData.point, at: ball.position, size: marks.thickness }));
    if (marks.ring.visible) {
      grabs.push({ kind: "ring", joint: view.held, at: marks.ring.position, size: marks.thickness * 1.5 * marks.ring.scale.x });
    }
    let best = null, bestDistance = Infinity;
    for (const grab of grabs) {
      const [sx, sy] = onScreen(grab.at);
      const distance = Math.hypot(sx - x, sy - y);
      if (distance < Math.max(22, pixels(grab.at, grab.size) + 8) && distance < bestDistance) { best = grab; bestDistance = distance; }
    }
    if (best) return best;
    bestDistance = 20;
    for (let p = 0; p < labels.length && points; p++) {
      const [sx, sy] = onScreen(v.fromArray(points, p * 3));
      const distance = Math.hypot(sx - x, sy - y);
      if (distance < bestDistance) { best = { kind: "joint", point: p }; bestDistance = distance; }
    }
    return best;
  };

  const words = (target) => {
    const { labels, holds, held, reaching } = view;
    if (!target) {
      return "drag the red ball or the ring to steer, click a joint to take hold of it; drag elsewhere to turn the camera, scroll to zoom";
    }
    if (target.kind === "target") return `drag the red ball: the ${labels[target.point]} reaches for it`;
    if (target.kind === "ring") return `drag the ring: turn the ${labels[target.joint]}`;
    const p = target.point;
    if (held >= 0) {
      return holds[p] === held ? `the ${labels[held]} is held: drag the ring to turn it` : `click: hold the ${labels[holds[p]]} instead`;
    }
    if (reaching >= 0) {
      return p === reaching ? `the ${labels[p]} reaches: drag the red ball` : `click: the ${labels[p]} reaches for the red ball instead`;
    }
    return `click: the ${labels[p]} reaches for a red ball you can drag`;
  };

  let drag = null, click = null, queued = null, timer = 0, lastSent = 0;
  const flush = () => {
    clearTimeout(timer);
    timer = 0;
    if (!queued) return;
    send(queued);
    queued = null;
    lastSent = performance.now();
    view.stats.sent++;
    if (drag && drag.firstSend === undefined) view.stats.firstSend = drag.firstSend = lastSent;
  };
  const sendSoon = (message) => {
    queued = message;
    const wait = SEND_MS - (performance.now() - lastSent);
    if (wait <= 0) flush();
    else if (!timer) timer = setTimeout(flush, wait);
  };

  const ray = (x, y) => {
    raycaster.setFromCamera({ x: x / canvas.clientWidth * 2 - 1, y: 1 - y / canvas.clientHeight * 2 }, camera);
    return raycaster.ray.intersectPlane(plane, hit);
  };
  const onDown = (e) => {
    const [x, y] = at(e);
    const target = pick(x, y);
    click = null;
    if (target && target.kind !== "joint") {
      e.stopImmediatePropagation(); // the camera stays still
      e.preventDefault();
      canvas.setPointerCapture(e.pointerId);
      plane.setFromNormalAndCoplanarPoint(camera.getWorldDirection(n), target.at);
      drag = { ...target, id: e.pointerId, grab: target.kind === "target" ? target.at.clone().sub(ray(x, y) || target.at) : null };
      say(words(target));
      return;
    }
    if (target) click = { point: target.point, x, y };
    say(words(target));
  };
  const onMove = (e) => {
    const [x, y] = at(e);
    if (!drag) {
      if (e.buttons === 0) {
        const target = pick(x, y);
        canvas.style.cursor = target ? (target.kind === "joint" ? "pointer" : "grab") : "";
        say(words(target));
      }
      return;
    }
    if (e.pointerId !== drag.id || !ray(x, y)) return;
    if (drag.kind === "target") {
      const position = hit.clone().add(drag.grab);
      view.moved = { point: drag.point, position, until: Infinity };
      sendSoon({ kind: "reach", point: drag.point, target: position.toArray() });
      say(`the ${view.labels[drag.point]} reaches for (${position.toArray().map((c) => c.toFixed(0)).join(", ")}) cm`);
    } else {
      const direction = hit.clone().sub(view.marks.start(v)).normalize();
      view.aim = { joint: drag.joint, direction, until: Infinity };
      sendSoon({ kind: "turn", joint: drag.joint, direction: direction.toArray() });
      view.stats.aim = direction.toArray();
      say(`turning the ${view.labels[drag.joint]}`);
    }
    view.changed();
  };
  const onUp = (e) => {
    const [x, y] = at(e);
    if (drag && e.pointerId === drag.id) {
      flush();
      const later = performance.now() + 1500; // shown where it was dropped until the engine's frames show it there
      if (view.moved) view.moved.until = later;
      if (view.aim) view.aim.until = later;
      drag = null;
      return;
    }
    if (click && Math.hypot(x - click.x, y - click.y) < CLICK_PX) {
      send({ kind: "select", point: click.point });
      view.stats.selected = click.point;
      say(`taking hold of the ${view.labels[view.held >= 0 ? view.holds[click.point] : click.point]}…`);
    }
    click = null;
  };
  const onCancel = () => { flush(); drag = click = null; };

  const onLeave = () => { if (!drag) say(words(null)); };
  // pointerdown before the camera's own listener, so that a grab can stop it
  const listeners = { pointerdown: onDown, pointermove: onMove, pointerup: onUp, pointercancel: onCancel, pointerleave: onLeave };
  for (const [name, f] of Object.entries(listeners)) canvas.addEventListener(name, f);
  say(words(null));
  return {
    dragging: () => drag !== null,
    dispose: () => { clearTimeout(timer); for (const [name, f] of Object.entries(listeners)) canvas.removeEventListener(name, f); },
  };
}
