"""From a movement in the camera's picture to the dancer drawn answering it, and each part on the way.

    python benchmarks/camera_latency.py [--video FILE] [--seconds S]

Starts `puppeteer app` (Voila) on loopback and opens it in headless Chromium whose fake camera plays
``--video`` (a .y4m or .mjpeg, looped; default: scikit-image's astronaut turned 20° one way and the other
about her right shoulder every 1.5 s, her wrist swinging, `person_video`), presses Start sound, starts the camera panel (the right wrist steering, a
target, mirrored) and watches for S seconds. Each swing of the wrist is found in the tracker's own log
(the first tracked picture with the wrist on the other side); its time is halfway between that picture
and the one before, since the step happened between them. Then, on the page's clock:

- tracking: the tracker's time for a picture (MoveNet on the WebAssembly backend);
- to the kernel and back: from the landmarks sent to the first frame whose target has crossed over
  arriving in the page (the message, the mapping and its smoothing, the engine's next step, the frames'
  batching on their way back);
- drawing: from that frame's arrival to its drawing (the view plays frames a fixed delay behind arrival,
  to smooth their bursts);
- the whole chain: from the step to the first drawn frame with the target across.

Prints each part's median, the tracker's frames per second, the share of pictures in which the wrist was
found, the view's frames per second and the sound's underruns; the last line is the JSON object of them.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from browser import app_server, chromium_page  # noqa: E402

W, H, FPS = 320, 240, 30
MIN_SCORE = 0.3  # the panel's: a keypoint seen from this confidence up
SHOULDER = (76, 97)  # px: the astronaut's right shoulder in her 200 × 200 picture, as MoveNet finds it


def person_video(path, turns=(-20, 20), hold: int = 45, gone: int = 0) -> None:
    """A .y4m (4:2:0, W × H, FPS) of scikit-image's astronaut turned about her right shoulder by each of
    ``turns`` (degrees, counter-clockwise as seen) in turn, ``hold`` frames each, so that her right wrist
    swings about the shoulder; then ``gone`` frames of the empty room. Chromium's fake camera loops it."""
    from PIL import Image
    from skimage import data

    person = Image.fromarray(data.astronaut()).resize((200, 200))

    def frame(turn):
        room = Image.new("RGB", (W, H), (128, 128, 128))
        if turn is not None:
            room.paste(person.rotate(turn, center=SHOULDER, fillcolor=(128, 128, 128)), (60, 40))
        rgb = np.asarray(room, dtype=float)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        planes = [
            0.257 * r + 0.504 * g + 0.098 * b + 16,
            -0.148 * r - 0.291 * g + 0.439 * b + 128,
            0.439 * r - 0.368 * g - 0.071 * b + 128,
        ]
        planes[1:] = [p.reshape(H // 2, 2, W // 2, 2).mean(axis=(1, 3)) for p in planes[1:]]
        return b"FRAME\n" + b"".join(np.clip(p, 0, 255).astype(np.uint8).tobytes() for p in planes)

    frames = {turn: frame(turn) for turn in (*turns, None)}
    with open(path, "wb") as f:
        f.write(f"YUV4MPEG2 W{W} H{H} F{FPS}:1 Ip A1:1 C420jpeg\n".encode())
        for turn in turns:
            f.write(frames[turn] * hold)
        f.write(frames[None] * gone)


def camera_flags(video) -> list[str]:
    """Chromium's fake camera playing ``video``, allowed without asking."""
    return ["--use-fake-device-for-media-stream", f"--use-file-for-fake-video-capture={video}", "--use-fake-ui-for-media-stream"]


def side_of(values, middle):
    return np.asarray(values) > middle


def chain(log, arrived, shown) -> dict:
    """The parts' times (ms) for every step of the person that the tracker saw; see the module's text."""
    log, arrived, shown = (np.asarray(a, dtype=float).reshape(-1, n) for a, n in ((log, 5), (arrived, 4), (shown, 4)))
    seen = log[log[:, 4] >= MIN_SCORE]
    if len(seen) < 4 or len(arrived) < 2 or len(shown) < 2:
        return {"steps": 0}
    wrist_side = side_of(seen[:, 2], (seen[:, 2].min() + seen[:, 2].max()) / 2)
    z_middle = (arrived[:, 3].min() + arrived[:, 3].max()) / 2
    arrived_side, shown_side = side_of(arrived[:, 3], z_middle), side_of(shown[:, 3], z_middle)
    # which target side goes with which wrist side: the one the most arrivals after the wrist's show
    later = np.searchsorted(arrived[:, 0], seen[:, 1])
    ok = later < len(arrived)
    same = np.mean(wrist_side[ok] == arrived_side[np.minimum(later[ok], len(arrived) - 1)]) >= 0.5
    parts = {"tracking": [], "to the kernel and back": [], "drawing": [], "the whole chain": []}
    for k in np.flatnonzero(wrist_side[1:] != wrist_side[:-1]) + 1:
        want = wrist_side[k] == same  # the target side that answers this step
        moved = (seen[k - 1, 0] + seen[k, 0]) / 2
        a = np.flatnonzero((arrived[:, 0] > seen[k, 1]) & (arrived_side == want))
        if not len(a):
            continue
        d = np.flatnonzero((shown[:, 0] >= arrived[a[0], 0]) & (shown_side == want))
        if not len(d):
            continue
        parts["tracking"].append(seen[k, 1] - seen[k, 0])
        parts["to the kernel and back"].append(arrived[a[0], 0] - seen[k, 1])
        parts["drawing"].append(shown[d[0], 0] - arrived[a[0], 0])
        parts["the whole chain"].append(shown[d[0], 0] - moved)
    return {"steps": len(parts["the whole chain"]), **{name: float(np.median(v)) if v else None for name, v in parts.items()}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--video", help="what the fake camera plays (.y4m or .mjpeg); default: the astronaut stepping")
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    home = Path(tempfile.mkdtemp(prefix="camera-latency-"))
    video = Path(args.video) if args.video else home / "person.y4m"
    if not args.video:
        person_video(video)
    with app_server(home) as url, chromium_page(home, extra_flags=camera_flags(video)) as page:
        page.goto(url)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=120_000)
        page.locator(".workbench-sound-start").click()
        page.get_by_text("camera (your body steers)").click()
        page.locator(".workbench-camera-start").click()
        page.wait_for_function("window.__workbench_cameras[0].frames > 5", timeout=120_000)
        start = page.evaluate("[window.__workbench_views[0].drawn, performance.now(), window.__workbench_sounds[0].underruns]")
        page.wait_for_timeout(args.seconds * 1000)
        end = page.evaluate("[window.__workbench_views[0].drawn, performance.now(), window.__workbench_sounds[0].underruns]")
        camera = page.evaluate("window.__workbench_cameras[0]")
        view = page.evaluate("({arrived: window.__workbench_views[0].arrived, shown: window.__workbench_views[0].shown})")
    log = np.asarray(camera["log"], dtype=float).reshape(-1, 5)
    recent = log[log[:, 0] >= start[1]]
    parts = chain(recent, view["arrived"], view["shown"])
    seconds = (end[1] - start[1]) / 1000
    result = {
        "median_ms": parts.get("the whole chain"),
        "tracking_ms": parts.get("tracking"),
        "to_kernel_and_back_ms": parts.get("to the kernel and back"),
        "drawing_ms": parts.get("drawing"),
        "steps": parts["steps"],
        "tracking_fps": len(recent) / seconds,
        "tracked_share": float(np.mean(recent[:, 4] >= MIN_SCORE)) if len(recent) else 0.0,
        "view_fps": (end[0] - start[0]) / seconds,
        "underruns": end[2] - start[2],
        "backend": camera["backend"],
    }
    print(f"{parts['steps']} steps of the person over {seconds:.0f} s:")
    for name in ("tracking", "to the kernel and back", "drawing", "the whole chain"):
        value = parts.get(name)
        print(f"  {name:24s} {'-' if value is None else f'{value:.0f} ms'} (median)")
    print(
        f"tracking {result['tracking_fps']:.1f} frames/s on {camera['backend']}, the wrist found in "
        f"{100 * result['tracked_share']:.0f} % of pictures; the view {result['view_fps']:.1f} frames/s; "
        f"{result['underruns']} sound underruns"
    )
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
