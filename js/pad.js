// The target pad (anywidget front end of workbench.widgets.target.TargetPad): drag to set a target's
// x (forward) and y (up), cm relative to the root. Grey dots show where the joint goes in the recording
// (what position control can reach); the red ring is the target.

function render({ model, el }) {
  const size = model.get("size");
  const canvas = document.createElement("canvas");
  canvas.className = "workbench-pad";
  canvas.title = "Drag to place the target: x forward, y up, cm from the hips; grey dots are where the joint goes in the recording.";
  canvas.width = canvas.height = size;
  canvas.style.cssText = "cursor:crosshair;border:1px solid #bbb;background:#fbfbf8;touch-action:none";
  el.append(canvas);
  const g = canvas.getContext("2d");

  const span = () => model.get("span"); // cm from the centre to each edge
  const toPixel = (x, y) => [(x / span() + 1) * size / 2, (1 - y / span()) * size / 2];
  const toCm = (px, py) => [(px / size * 2 - 1) * span(), (1 - py / size * 2) * span()];

  const draw = () => {
    g.clearRect(0, 0, size, size);
    g.strokeStyle = "#ddd";
    g.beginPath();
    g.moveTo(size / 2, 0); g.lineTo(size / 2, size); g.moveTo(0, size / 2); g.lineTo(size, size / 2);
    g.stroke();
    g.fillStyle = "rgba(90,110,140,0.35)";
    const cloud = model.get("cloud");
    for (let i = 0; i < cloud.length; i += 2) {
      const [px, py] = toPixel(cloud[i], cloud[i + 1]);
      g.fillRect(px - 1, py - 1, 2, 2);
    }
    g.fillStyle = "#666";
    g.font = "10px sans-serif";
    g.fillText(`x forward (cm) ±${span()}`, 4, size - 4);
    g.fillText("y up", size / 2 + 3, 24);
    g.fillText(`target x ${model.get("x").toFixed(0)} cm, y ${model.get("y").toFixed(0)} cm`, 4, 12);
    const [tx, ty] = toPixel(model.get("x"), model.get("y"));
    g.strokeStyle = model.get("active") ? "#d62020" : "#999";
    g.lineWidth = 2;
    g.beginPath();
    g.arc(tx, ty, 6, 0, 2 * Math.PI);
    g.stroke();
    g.lineWidth = 1;
  };

  let dragging = false;
  const move = (e) => {
    const r = canvas.getBoundingClientRect();
    const [x, y] = toCm((e.clientX - r.left) * size / r.width, (e.clientY - r.top) * size / r.height);
    const clamp = (v) => Math.round(Math.max(-span(), Math.min(span(), v)));
    model.set({ x: clamp(x), y: clamp(y) });
    model.save_changes();
  };
  canvas.addEventListener("pointerdown", (e) => { dragging = true; canvas.setPointerCapture(e.pointerId); move(e); });
  canvas.addEventListener("pointermove", (e) => dragging && move(e));
  canvas.addEventListener("pointerup", () => { dragging = false; });
  for (const name of ["x", "y", "cloud", "active", "span"]) model.on(`change:${name}`, draw);
  draw();
}

export default { render };
