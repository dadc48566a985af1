// Camera presets, and the framing that keeps everything that matters in view: the dancer's reach over the
// recording, the ghost, the instrument's filters, the floor and the targets.
import * as THREE from "three";

// directions from the centre toward the camera; the dancer faces +X, its right is +Z
export const PRESETS = { front: [1, 0.12, 0], side: [0, 0.12, 1], top: [0.002, 1, 0] };

const corner = new THREE.Vector3(), right = new THREE.Vector3(), up = new THREE.Vector3(), back = new THREE.Vector3();

// Puts `camera` on the line from the centre of `box` along `direction`, just far enough that every
// corner of the box is inside the picture (`around`: for any turn about the vertical, as an orbit needs).
export function frame(camera, controls, box, direction, around = false) {
  const centre = box.getCenter(new THREE.Vector3());
  const corners = [];
  const half = box.getSize(new THREE.Vector3()).multiplyScalar(0.5);
  if (around) half.x = half.z = Math.hypot(half.x, half.z);
  for (const sx of [-1, 1]) for (const sy of [-1, 1]) for (const sz of [-1, 1]) corners.push([sx * half.x, sy * half.y, sz * half.z]);
  back.fromArray(direction).normalize();
  right.crossVectors(camera.up.set(0, 1, 0), back).normalize();
  up.crossVectors(back, right);
  const tanV = Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)), tanH = tanV * camera.aspect;
  let distance = 0;
  for (const c of corners) {
    corner.fromArray(c);
    const reach = Math.max(Math.abs(corner.dot(right)) / tanH, Math.abs(corner.dot(up)) / tanV);
    distance = Math.max(distance, corner.dot(back) + 1.06 * reach);
  }
  camera.position.copy(centre).addScaledVector(back, distance);
  camera.far = Math.max(5000, distance * 4);
  camera.updateProjectionMatrix();
  controls.target.copy(centre);
  controls.update();
}

// Whether every corner of `box` is in the picture (for the tests and the benchmark).
export function inView(camera, box) {
  camera.updateMatrixWorld();
  for (const x of [box.min.x, box.max.x]) for (const y of [box.min.y, box.max.y]) for (const z of [box.min.z, box.max.z]) {
    corner.set(x, y, z).project(camera);
    if (Math.abs(corner.x) > 1.001 || Math.abs(corner.y) > 1.001 || corner.z > 1) return false;
  }
  return true;
}
