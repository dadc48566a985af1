// Hands-on control in the view: drag a red ball (a reach target) or the ring at the red box's end (the
// held joint's bone) on a plane facing the camera; click (tap) a joint to take hold of it. Pointer
// events, so a finger works as a mouse does; a grab is found on the screen, within a finger's width.
// What a drag or click asks for goes to the kernel as a message; the engine's answer comes back in the
// frames (and in every panel), so the view shows what the engine really does.
import * as THREE from "three";

const SEND_MS = 40; // at most this often while dragging: the kernel's thread serves the panels too
const CLICK_PX = 6;
// how near a ball or the ring a press takes hold of it (CSS pixels): a mouse, and a finger, which covers more
const GRAB_PX = { mouse: 30, touch: 48 };
const OUTSIDE_CM = 15; // a target this far from every recorded position of its joint is beyond its reach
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
  const pick = (x, y, pointer = "mouse") => {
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
      const reach = Math.max(GRAB_PX[pointer] || GRAB_PX.mouse, pixels(grab.at, grab.size) + 8);
      if (distance < reach && distance < bestDistance) { best = grab; bestDistance = distance; }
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
    if (target.kind === "target") return `drag the red ball: the ${labels[target.point]} reaches for it (with shift: nearer or farther)`;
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
  // a ball moves on the plane facing the camera through where it is, so that its depth is kept; with
  // shift held it moves farther (pointer up) or nearer (down) along the line of sight through it instead.
  // Either way starts again from where the ball is whenever shift is pressed or let go.
  const anchor = (x, y, position, depth) => {
    plane.setFromNormalAndCoplanarPoint(camera.getWorldDirection(n), position);
    drag.depth = depth;
    drag.from = { x, y, position: position.clone(), cm: position.distanceTo(camera.position) * 2 * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)) / canvas.clientHeight };
    drag.grab = position.clone().sub(ray(x, y) || position);
  };
  const dragged = (x, y, depth) => {
    if (drag.depth !== depth) anchor(x, y, view.moved ? view.moved.position : drag.at, depth);
    if (depth) { // along the line from the camera through the ball: it stays where it is on the screen
      const along = drag.from.position.clone().sub(camera.position).normalize();
      return drag.from.position.clone().addScaledVector(along, (drag.from.y - y) * drag.from.cm);
    }
    return ray(x, y) ? hit.clone().add(drag.grab) : null;
  };
  // how far a target is from the nearest recorded position of its joint (cm; null: not known)
  const outside = (position) => {
    const region = view.region;
    if (!region || region.point !== drag.point || !region.points.length) return null;
    let best = Infinity;
    for (let i = 0; i < region.points.length; i += 3) {
      best = Math.min(best, v.fromArray(region.points, i).distanceTo(position));
    }
    return best;
  };
  const onDown = (e) => {
    const [x, y] = at(e);
    const target = pick(x, y, e.pointerType);
    click = null;
    if (target && target.kind !== "joint") {
      e.stopImmediatePropagation(); // the camera stays still
      e.preventDefault();
      canvas.setPointerCapture(e.pointerId);
      drag = { ...target, id: e.pointerId };
      anchor(x, y, target.at, e.shiftKey && target.kind === "target");
      canvas.style.cursor = "grabbing";
      view.stats.grabbed = (view.stats.grabbed || 0) + 1;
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
        const target = pick(x, y, e.pointerType);
        canvas.style.cursor = target ? (target.kind === "joint" ? "pointer" : "grab") : "";
        view.marks.hover(target && target.kind === "target" ? target.point : null);
        view.changed();
        say(words(target));
      }
      return;
    }
    if (e.pointerId !== drag.id) return;
    if (drag.kind === "target") {
      const position = dragged(x, y, e.shiftKey);
      if (!position) return;
      view.moved = { point: drag.point, position, until: Infinity };
      sendSoon({ kind: "reach", point: drag.point, target: position.toArray() });
      const away = outside(position);
      const where = `(${position.toArray().map((c) => c.toFixed(0)).join(", ")}) cm`;
      say(away !== null && away > OUTSIDE_CM
        ? `${where} is ${away.toFixed(0)} cm beyond where the ${view.labels[drag.point]} was ever recorded: it gets as near as it can`
        : `the ${view.labels[drag.point]} reaches for ${where}`);
      view.stats.outside = away;
    } else {
      if (!ray(x, y)) return;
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
      canvas.style.cursor = "grab";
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
