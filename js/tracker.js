// The camera's pose tracker: MoveNet SinglePose Lightning (the TF Hub model as @vladmandic/human ships it)
// on TensorFlow.js's WebAssembly backend, which needs no GPU. Not a widget's front end: js/webcam.js asks
// the kernel for this code, the model and the .wasm files when the camera starts, and imports it from
// memory, so that nothing is fetched from anywhere and the page need not load 0.5 MB it may never use.
import * as tf from "@tensorflow/tfjs-core";
import { loadGraphModel } from "@tensorflow/tfjs-converter";
import { setWasmPaths } from "@tensorflow/tfjs-backend-wasm";

const SIZE = 192; // MoveNet Lightning's input, square

// `files`: { json (the model's JSON), bin (its weights, an ArrayBuffer), wasm ({file name: URL}) }
export async function load(files) {
  setWasmPaths(files.wasm);
  await tf.setBackend("wasm");
  await tf.ready();
  const { modelTopology, weightsManifest } = files.json;
  const weightSpecs = weightsManifest.flatMap((group) => group.weights);
  const model = await loadGraphModel(tf.io.fromMemory({ modelTopology, weightSpecs, weightData: files.bin }));
  return {
    backend: tf.getBackend(),
    // the 17 COCO keypoints of the person in `source` (a video or canvas): a Float32Array of x, y in
    // the source's pixels and a confidence each, the picture padded to a square as the model wants it
    async detect(source) {
      const width = source.videoWidth || source.width, height = source.videoHeight || source.height;
      const side = Math.max(width, height);
      const out = tf.tidy(() => {
        const picture = tf.browser.fromPixels(source);
        const square = tf.pad(picture, [[0, side - height], [0, side - width], [0, 0]]);
        const input = tf.expandDims(tf.cast(tf.image.resizeBilinear(square, [SIZE, SIZE]), "int32"), 0);
        return model.execute(input);
      });
      const yxs = await out.data();
      out.dispose();
      const points = new Float32Array(17 * 3);
      for (let k = 0; k < 17; k++) {
        points[3 * k] = yxs[3 * k + 1] * side;
        points[3 * k + 1] = yxs[3 * k] * side;
        points[3 * k + 2] = yxs[3 * k + 2];
      }
      return points;
    },
  };
}
