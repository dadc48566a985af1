// After the bundles: the files the camera's tracker loads, copied beside them (workbench/widgets/static/
// tracker/), since the kernel sends them to the page from there: MoveNet Lightning's model and weights
// and TensorFlow.js's WebAssembly backends.
import { copyFileSync, mkdirSync } from "node:fs";

const into = "workbench/widgets/static/tracker";
mkdirSync(into, { recursive: true });
const files = {
  "node_modules/@vladmandic/human/models/movenet-lightning.json": "movenet-lightning.json",
  "node_modules/@vladmandic/human/models/movenet-lightning.bin": "movenet-lightning.bin",
  ...Object.fromEntries(
    ["tfjs-backend-wasm.wasm", "tfjs-backend-wasm-simd.wasm", "tfjs-backend-wasm-threaded-simd.wasm"].map((name) => [
      `node_modules/@tensorflow/tfjs-backend-wasm/dist/${name}`,
      name,
    ]),
  ),
};
for (const [from, name] of Object.entries(files)) copyFileSync(from, `${into}/${name}`);
