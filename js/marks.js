// What the view marks besides the figure: the instrument's filters (quiet until struck), a glow on the
// joint that struck one, the controlled joint's trail, the red box with its ring (orientation control)
// and the red balls (position-control targets).
import * as THREE from "three";

const X = new THREE.Vector3(1, 0, 0);
const RED = 0xd62020;

// Round dots as point sprites, one vertex each, `size` cm across, shaded toward the rim like a ball:
// software WebGL spends its time per triangle, and a ball made of triangles costs a hundred of them.
class Dots {
  constructor(count, opacity = 1) {
    const geometry = new THREE.BufferGeometry();
    this.position = new THREE.BufferAttribute(new Float32Array(count * 3), 3);
    this.colour = new THREE.BufferAttribute(new Float32Array(count * 3), 3);
    this.size = new THREE.BufferAttribute(new Float32Array(count), 1);
    geometry.setAttribute("position", this.position);
    geometry.setAttribute("colour", this.colour);
    geometry.setAttribute("size", this.size);
    this.scale = { value: 1 };
    this.points = new THREE.Points(geometry, new THREE.ShaderMaterial({
      uniforms: { scale: this.scale, opacity: { value: opacity } },
      transparent: opacity < 1, depthWrite: opacity >= 1,
      vertexShader: `attribute float size; attribute vec3 colour; uniform float scale; varying vec3 vColour;
        void main() {
          vColour = colour;
          vec4 p = modelViewMatrix * vec4(position, 1.0);
          gl_Position = projectionMatrix * p;
          gl_PointSize = size * scale / -p.z;
        }`,
      fragmentShader: `uniform float opacity; varying vec3 vColour;
        void main() { vec2 c = gl_PointCoord * 2.0 - 1.0; float r2 = dot(c, c); if (r2 > 1.0) discard;
          gl_FragColor = vec4(vColour * (1.0 - 0.3 * r2), opacity);
          #include <colorspace_fragment>
        }`,
    }));
    this.points.frustumCulled = false;
  }

  // for a canvas `height` CSS pixels tall (times the pixel ratio) seen through `fov` degrees
  fit(height, fov) { this.scale.value = height / (2 * Math.tan(THREE.MathUtils.degToRad(fov / 2))); }

  set(i, x, y, z, size, colour) {
    this.position.setXYZ(i, x, y, z);
    this.size.setX(i, size);
    this.colour.setXYZ(i, colour.r, colour.g, colour.b);
  }

  show(count) { // draw the first `count`
    this.points.geometry.setDrawRange(0, count);
    this.position.needsUpdate = this.size.needsUpdate = this.colour.needsUpdate = true;
  }
}

// Each filter a small pale dot; struck, it grows and glows amber with its light (0..1, which the
// kernel fades as the filter rings down).
export class Filters {
  constructor(positions) {
    this.positions = positions;
    this.count = positions.length / 3;
    this.dots = new Dots(this.count);
    this.quiet = new THREE.Color(0xb4bcc6);
    this.lit = new THREE.Color(0xff9800);
    this.colour = new THREE.Color();
    this.set(new Float32Array(this.count));
  }

  set(levels) {
    const at = this.positions;
    for (let i = 0; i < this.count; i++) {
      const light = Math.min(1, Math.max(0, levels[i] || 0));
      const colour = this.colour.copy(this.quiet).lerp(this.lit, Math.min(1, 2 * light));
      this.dots.set(i, at[i * 3], at[i * 3 + 1], at[i * 3 + 2], 2.4 + 8.6 * light * light, colour);
    }
    this.dots.show(this.count);
  }
}

// An amber glow around each point that has just struck a filter, shrinking away in `GLOW_MS`.
const GLOW_MS = 500;
export class Glows {
  constructor(radii) {
    this.radii = radii;
    this.struck = new Float64Array(radii.length).fill(-Infinity);
    this.dots = new Dots(radii.length, 0.55);
    this.colour = new THREE.Color(0xffa000);
  }

  strike(point, now) { this.struck[point] = now; }

  // Places the glows at `points`; returns how many are still glowing (the view redraws while one is).
  update(points, now) {
    let glowing = 0;
    for (let p = 0; p < this.radii.length; p++) {
      const left = 1 - (now - this.struck[p]) / GLOW_MS;
      if (left <= 0) continue;
      const size = 2 * Math.max(this.radii[p], 3) * (1.4 + 1.2 * left);
      this.dots.set(glowing++, points[p * 3], points[p * 3 + 1], points[p * 3 + 2], size, this.colour);
    }
    this.dots.show(glowing);
    return glowing;
  }
}

// Where one point has been over the last second: dots, red and large for the newest, pale and small
// for the oldest.
export class Trail {
  constructor(length = 50) {
    this.length = length;
    this.points = [];
    this.point = -1;
    this.dots = new Dots(length);
    this.newest = new THREE.Color(RED);
    this.oldest = new THREE.Color(0xf0d0d0);
    this.colour = new THREE.Color();
  }

  get count() { return this.points.length; }

  // `point`'s place in this frame's `points` (−1: no point is controlled)
  add(point, points) {
    if (point !== this.point) { this.points = []; this.point = point; }
    if (point >= 0) this.points.push([points[point * 3], points[point * 3 + 1], points[point * 3 + 2]]);
    if (this.points.length > this.length) this.points.shift();
    const k = this.points.length;
    this.points.forEach(([x, y, z], i) => {
      const age = (k - 1 - i) / (this.length - 1); // 0 newest … 1 a second old
      this.dots.set(i, x, y, z, 4.8 - 3.6 * age, this.colour.copy(this.newest).lerp(this.oldest, age));
    });
    this.dots.show(k);
  }
}

// Where the reaching joint was ever recorded (its window positions, as the reach's index holds them): a
// faint cloud of small dots, the region within which the joint can get to a target.
export class Region {
  constructor(count = 600) {
    this.dots = new Dots(count, 0.35);
    this.colour = new THREE.Color(0xe07070);
    this.point = -1;
    this.points = new Float32Array(0);
  }

  // positions: flat N×3 of `point`'s recorded positions (at most the dots' count)
  set(point, positions) {
    this.point = point;
    this.points = positions;
    const n = Math.min(positions.length / 3, this.dots.size.count);
    for (let i = 0; i < n; i++) this.dots.set(i, positions[i * 3], positions[i * 3 + 1], positions[i * 3 + 2], 1.6, this.colour);
    this.dots.show(n);
  }
}

// The red box along the held joint's bone, with a ring at its far end to drag (the bone swings toward
// the pointer), and the red target balls, one per reaching point.
export class Controls3D {
  constructor(scene, thickness) {
    this.thickness = thickness;
    this.red = new THREE.MeshLambertMaterial({ color: RED, emissive: 0x300000 });
    this.box = new THREE.Mesh(new THREE.BoxGeometry(1, 1, 1), this.red);
    this.ring = new THREE.Mesh(new THREE.TorusGeometry(thickness * 1.25, thickness * 0.26, 8, 24).rotateY(Math.PI / 2),
      new THREE.MeshLambertMaterial({ color: 0xff5030, emissive: 0x401000 }));
    this.box.visible = this.ring.visible = false;
    this.balls = [];
    this.scene = scene;
    scene.add(this.box, this.ring);
  }

  // box: [centre xyz, rotation wxyz, length] (NaN: none); aim: a direction to show instead (a drag in
  // progress); around: the held limb's radius, which the box encloses
  setBox(box, aim, around = 0) {
    this.box.visible = this.ring.visible = !Number.isNaN(box[0]);
    if (!this.box.visible) return;
    const length = box[7];
    this.box.quaternion.set(box[4], box[5], box[6], box[3]); // three.js takes x, y, z, w
    this.box.position.set(box[0], box[1], box[2]);
    if (aim) { // swing the shown box about its start to the direction being dragged
      const start = this.start(new THREE.Vector3());
      this.box.quaternion.setFromUnitVectors(X, aim);
      this.box.position.copy(start).addScaledVector(aim, length / 2);
    }
    const thickness = Math.max(this.thickness, 2.3 * around);
    this.box.scale.set(length, thickness, thickness);
    this.ring.scale.setScalar(thickness / this.thickness);
    this.ring.quaternion.copy(this.box.quaternion);
    this.end(this.ring.position);
  }

  // the held joint's end of the box, and the far end where the ring is
  start(out) { return out.copy(X).applyQuaternion(this.box.quaternion).multiplyScalar(-this.box.scale.x / 2).add(this.box.position); }
  end(out) { return out.copy(X).applyQuaternion(this.box.quaternion).multiplyScalar(this.box.scale.x / 2).add(this.box.position); }

  // the ball of `point` (null: none) shown larger, as one that a press takes hold of
  hover(point) {
    for (const ball of this.balls) ball.scale.setScalar(ball.visible && ball.userData.point === point ? 1.35 : 1);
  }

  // targets: flat K×4 (point, x, y, z); moved: {point, position} shown instead while it is dragged
  setTargets(targets, moved) {
    const k = targets.length / 4;
    while (this.balls.length < k) {
      const ball = new THREE.Mesh(new THREE.SphereGeometry(this.thickness * 0.9, 16, 10), this.red);
      this.balls.push(ball);
      this.scene.add(ball);
    }
    this.balls.forEach((ball, i) => {
      ball.visible = i < k;
      if (!ball.visible) return;
      ball.userData.point = targets[i * 4];
      if (moved && moved.point === ball.userData.point) ball.position.copy(moved.position);
      else ball.position.set(targets[i * 4 + 1], targets[i * 4 + 2], targets[i * 4 + 3]);
    });
  }
}
