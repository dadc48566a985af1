// The dancer's figure (and the ghost's): a tapered tube along each bone, a ball at each joint and a
// larger head, lit; a soft contact shadow on the floor under each point; or the plain stick figure.
// Positions are flat P×3 arrays in cm, +Y up. No shadow maps: software WebGL draws these blobs cheaply.
import * as THREE from "three";

const UP = new THREE.Vector3(0, 1, 0);
const NO_TURN = new THREE.Quaternion();
const a = new THREE.Vector3(), b = new THREE.Vector3(), d = new THREE.Vector3(), s = new THREE.Vector3();
const m = new THREE.Matrix4(), q = new THREE.Quaternion();

// a tube is this much narrower at the child's end than at the parent's
const TAPER = 0.8;

// The scene's light: a hemisphere (sky, ground) and a sun. The body is lit by it as three.js's Lambert
// material would be, but per vertex (tubes) and as point sprites (balls), since software WebGL pays
// for every pixel and every triangle: a ball of triangles costs a hundred of them, a sprite one vertex.
export const LIGHT = { sky: 0xffffff, ground: 0x8a8478, hemisphere: 1.5, sun: 1.7, from: [200, 400, 260] };
const LIT = `uniform vec3 colour, sky, ground, sun, towardSun;
  vec3 lit(vec3 n) { return colour * (mix(ground, sky, 0.5 * n.y + 0.5) + sun * max(dot(n, towardSun), 0.0)); }`;

function litMaterial(colour, opacity, shaders, uniforms = {}) {
  const c = (hex, scale) => new THREE.Color(hex).multiplyScalar(scale / Math.PI);
  return new THREE.ShaderMaterial({
    transparent: opacity < 1, depthWrite: opacity >= 1, ...shaders,
    uniforms: { colour: { value: new THREE.Color(colour) }, opacity: { value: opacity }, sky: { value: c(LIGHT.sky, LIGHT.hemisphere) },
                ground: { value: c(LIGHT.ground, LIGHT.hemisphere) }, sun: { value: c(0xffffff, LIGHT.sun) },
                towardSun: { value: new THREE.Vector3(...LIGHT.from).normalize() }, ...uniforms },
  });
}

// tubes: instanced, each a turn times a scale, lit per vertex
const TUBE = {
  vertexShader: `${LIT} varying vec3 vColour;
    void main() {
      mat3 m = mat3(instanceMatrix);  // its inverse transpose turns the normals
      vec3 n = m * (normal / max(vec3(dot(m[0], m[0]), dot(m[1], m[1]), dot(m[2], m[2])), vec3(1e-8)));
      vColour = lit(normalize(mat3(modelMatrix) * n));
      gl_Position = projectionMatrix * viewMatrix * modelMatrix * instanceMatrix * vec4(position, 1.0);
    }`,
  fragmentShader: `uniform float opacity; varying vec3 vColour;
    void main() { gl_FragColor = vec4(vColour, opacity);
      #include <colorspace_fragment>
    }`,
};

// balls: point sprites `size` cm across, shaded and at the depth of a sphere (so a tube's end inside
// one stays hidden)
const BALL = {
  vertexShader: `attribute float size; uniform float scale; varying float vCentre, vRadius; varying vec2 vDepth;
    void main() {
      vec4 p = modelViewMatrix * vec4(position, 1.0);
      gl_Position = size > 0.0 ? projectionMatrix * p : vec4(2.0, 2.0, 2.0, 1.0);  // none: outside the picture
      gl_PointSize = size * scale / -p.z;
      vCentre = p.z;
      vRadius = size / 2.0;
      vDepth = vec2(projectionMatrix[2].z, projectionMatrix[3].z);
    }`,
  fragmentShader: `${LIT} uniform float opacity; varying float vCentre, vRadius; varying vec2 vDepth;
    void main() {
      vec2 c = gl_PointCoord * 2.0 - 1.0;
      float r2 = dot(c, c);
      if (r2 > 1.0) discard;
      vec3 n = vec3(c.x, -c.y, sqrt(1.0 - r2));  // the sphere's normal, seen from the camera
      float z = vCentre + vRadius * n.z;
      gl_FragDepth = 0.5 * (vDepth.x * z + vDepth.y) / -z + 0.5;
      gl_FragColor = vec4(lit(transpose(mat3(viewMatrix)) * n), opacity);
      #include <colorspace_fragment>
    }`,
};

export class Body {
  // bones: flat (child, parent) pairs; radii: cm per point (0: not drawn); head: [point, a, b, t], the
  // head's ball at a + t·(b − a) with the head point's radius; detail: the share of the full tessellation
  constructor({ bones, radii, head, colour, opacity = 1, detail = 1 }) {
    this.radii = radii;
    this.head = head;
    this.group = new THREE.Group();
    this.bones = [];
    for (let k = 0; k < bones.length; k += 2) {
      const child = bones[k], parent = bones[k + 1];
      const radius = Math.min(radii[parent], radii[child] / TAPER); // no wider than the balls at its ends
      if (radius > 0) this.bones.push([child, parent, radius]); // (a tube inside the head has none)
    }
    this.tubes = new THREE.InstancedMesh(new THREE.CylinderGeometry(TAPER, 1, 1, Math.round(12 * detail), 1, true).translate(0, 0.5, 0),
      litMaterial(colour, opacity, TUBE), this.bones.length);
    // one ball for each point, and the head's (the head point's own ball is none)
    const n = radii.length + 1, geometry = new THREE.BufferGeometry();
    this.at = new THREE.BufferAttribute(new Float32Array(n * 3), 3);
    const sizes = radii.map((r, p) => (head.length && p === head[0] ? 0 : 2 * r));
    geometry.setAttribute("position", this.at);
    geometry.setAttribute("size", new THREE.BufferAttribute(new Float32Array([...sizes, head.length ? 2 * radii[head[0]] : 0]), 1));
    this.scale = { value: 1 };
    this.balls = new THREE.Points(geometry, litMaterial(colour, opacity, BALL, { scale: this.scale }));
    this.tubes.frustumCulled = this.balls.frustumCulled = false;
    this.group.add(this.tubes, this.balls);
  }

  // for a canvas `height` pixels tall seen through `fov` degrees
  fit(height, fov) { this.scale.value = height / (2 * Math.tan(THREE.MathUtils.degToRad(fov / 2))); }

  update(points) {
    this.bones.forEach(([child, parent, radius], i) => {
      a.fromArray(points, parent * 3);
      d.fromArray(points, child * 3).sub(a);
      const length = d.length();
      q.setFromUnitVectors(UP, length > 1e-6 ? d.divideScalar(length) : UP);
      this.tubes.setMatrixAt(i, m.compose(a, q, s.set(radius, length, radius)));
    });
    this.tubes.instanceMatrix.needsUpdate = true;
    this.at.array.set(points);
    if (this.head.length) {
      const [, from, to, t] = this.head;
      a.lerpVectors(a.fromArray(points, from * 3), b.fromArray(points, to * 3), t).toArray(this.at.array, this.radii.length * 3);
    }
    this.at.needsUpdate = true;
  }
}

// A soft dark blob on the floor under each point near it (within `REACH` cm): dark and small where the
// point touches the floor, wider and fainter above it, so that feet and knees meet the floor.
const REACH = 45;
export class Shadow {
  constructor(radii, floorY) {
    this.radii = radii;
    this.floorY = floorY;
    const geometry = new THREE.PlaneGeometry(1, 1).rotateX(-Math.PI / 2);
    this.shade = new THREE.InstancedBufferAttribute(new Float32Array(radii.length), 1);
    geometry.setAttribute("shade", this.shade);
    const material = new THREE.ShaderMaterial({
      transparent: true, depthWrite: false,
      vertexShader: `attribute float shade; varying float vShade; varying vec2 vUv;
        void main() { vShade = shade; vUv = uv; gl_Position = projectionMatrix * modelViewMatrix * instanceMatrix * vec4(position, 1.0); }`,
      fragmentShader: `varying float vShade; varying vec2 vUv;
        void main() { float r = length(vUv - 0.5) * 2.0; gl_FragColor = vec4(0.05, 0.06, 0.1, vShade * (1.0 - smoothstep(0.0, 1.0, r))); }`,
    });
    this.mesh = new THREE.InstancedMesh(geometry, material, radii.length);
    this.mesh.frustumCulled = false;
  }

  update(points, offset = [0, 0, 0]) {
    let n = 0; // only the blobs there are are drawn: software WebGL pays for every blended pixel
    for (let p = 0; p < this.radii.length; p++) {
      const r = this.radii[p];
      const h = Math.max(0, points[p * 3 + 1] + offset[1] - this.floorY - r);
      if (!(r > 0) || h >= REACH) continue;
      const near = 1 - h / REACH, size = r * 2.6 + h * 0.3;
      this.shade.array[n] = 0.55 * near * near;
      a.set(points[p * 3] + offset[0], this.floorY + 0.3, points[p * 3 + 2] + offset[2]);
      this.mesh.setMatrixAt(n++, m.compose(a, NO_TURN, s.set(size, 1, size)));
    }
    this.mesh.count = n;
    this.shade.needsUpdate = true;
    this.mesh.instanceMatrix.needsUpdate = true;
  }
}

// The plain stick figure: a line per bone and a dot per point (the view's `simple` mode).
export class Stick {
  constructor(bones, nPoints, colour, opacity = 1) {
    this.bones = bones;
    this.group = new THREE.Group();
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(bones.length * 3), 3));
    this.lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: colour, transparent: opacity < 1, opacity }));
    this.lines.frustumCulled = false;
    const material = new THREE.MeshBasicMaterial({ color: colour, transparent: opacity < 1, opacity });
    this.dots = new THREE.InstancedMesh(new THREE.SphereGeometry(2.2, 8, 6), material, nPoints);
    this.dots.frustumCulled = false;
    this.group.add(this.lines, this.dots);
  }

  update(points) {
    const out = this.lines.geometry.attributes.position.array;
    for (let k = 0; k < this.bones.length; k++) out.set(points.subarray(this.bones[k] * 3, this.bones[k] * 3 + 3), k * 3);
    this.lines.geometry.attributes.position.needsUpdate = true;
    for (let p = 0; p < this.dots.count; p++) this.dots.setMatrixAt(p, m.makeTranslation(a.fromArray(points, p * 3)));
    this.dots.instanceMatrix.needsUpdate = true;
  }
}
