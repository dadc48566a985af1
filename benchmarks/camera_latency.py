"""From a movement in the camera's picture to the dancer drawn answering it, and each part on the way;
with ``--sensor``, the same for the sensor's way.

    python benchmarks/camera_latency.py [--video FILE | --sensor] [--seconds S] [--chunk-frames N] [--delay-ms D]

Starts `puppeteer app` (Voila) on loopback and opens it in headless Chromium whose fake camera plays
``--video`` (a .y4m or .mjpeg, looped; default: scikit-image's astronaut turned 20° one way and the other
about her right shoulder every 1.5 s, her wrist swinging, `person_video`), presses Start sound, starts
the camera panel (the right wrist steering, a target, mirrored), times the tracker alone for up to 10 s
with the dancer paused (nothing to draw, no sound), then plays it and watches for S seconds. Each swing
of the wrist is found in the tracker's own log (the first tracked picture with the wrist on the other
side); its time is halfway between that picture and the one before, since the step happened between
them. Then, on the page's clock:

- tracking: the tracker's time for a picture (MoveNet on the WebAssembly backend);
- to the kernel and back: from the landmarks sent to the first frame whose target has crossed over
  arriving in the page (the message, the mapping and its smoothing, the engine's next step, the frames'
  batching on their way back: ``--chunk-frames``);
- drawing: from that frame's arrival to its drawing (the view's jitter buffer, ``--delay-ms``);
- the ball drawn: from the step to the first drawn frame with the target (the red ball) across;
- the hand after the ball: from there to the first drawn frame with the dancer's hand across (the
  engine's step and the grip's own lag);
- the whole chain: from the step to the hand drawn across, the dancer answering.

``--sensor``: a simulated BNO055 on a pseudo-terminal in this process, connected in the sensor panel and
driving, turns 40° to one side and the other of ahead every 1.5 s; a turn's time is the simulator's,
read on the page's clock, and its parts are the way to the kernel and back (the sensor's reading
included), drawing, the ball and the hand.

Prints each part's median, the tracker's pictures per second (alone and beside the dancer), the share of
pictures in which the wrist was found, the view's frames per second, those it skipped, those that came
after their turn and its cushion, the sound's buffer (what is queued in the page, sampled twice a second)
and its underruns, and from a trace of 3 s after the run what the page's own thread did (`page_threads`);
the last line is the JSON object of them. ``--chunk-frames`` and ``--delay-ms`` serve the app's page with
the view set otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from browser import app_server, chromium_page, voila_server  # noqa: E402

W, H, FPS = 320, 240, 30
MIN_SCORE = 0.3  # the panel's: a keypoint seen from this confidence up
TURNED_ABOUT = (76, 97)  # px, in her 200 × 200 picture: the point she is turned about, by her right shoulder's collar
RIGHT_SHOULDER = (42, 100)  # px, in the same picture: her right shoulder, as MoveNet finds it where she fills its input
#: each part's name as printed, and its key in the JSON object (the sensor's way has no tracking)
PARTS = {
    "tracking": "tracking_ms",
    "to the kernel and back": "to_kernel_and_back_ms",
    "drawing": "drawing_ms",
    "the ball drawn": "ball_ms",
    "the hand after the ball": "hand_after_ball_ms",
    "the whole chain": "median_ms",
}


def person_video(
    path, turns=(-20, 20), hold: int = 45, gone: int = 0, size: int = 200, at=(60, 40), picture=(W, H), second=None
) -> None:
    """A .y4m (4:2:0, ``picture`` pixels, FPS) of scikit-image's astronaut, ``size`` pixels square with her
    top left ``at``, turned about her right shoulder (`TURNED_ABOUT`) by each of ``turns`` (degrees,
    counter-clockwise as seen) in turn, ``hold`` frames each, so that her right wrist swings about the
    shoulder; then ``gone`` frames of the empty room. ``second``, (size, top left): another person standing
    still, the astronaut mirrored. Chromium's fake camera loops it."""
    from PIL import Image
    from skimage import data

    person = Image.fromarray(data.astronaut()).resize((size, size))
    width, height = picture
    centre = tuple(c * size / 200 for c in TURNED_ABOUT)

    def frame(turn):
        room = Image.new("RGB", (width, height), (128, 128, 128))
        if second is not None:
            other = Image.fromarray(data.astronaut()).transpose(Image.Transpose.FLIP_LEFT_RIGHT)
            room.paste(other.resize((second[0], second[0])), second[1])
        if turn is not None:
            room.paste(person.rotate(turn, center=centre, fillcolor=(128, 128, 128)), at)
        rgb = np.asarray(room, dtype=float)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        planes = [
            0.257 * r + 0.504 * g + 0.098 * b + 16,
            -0.148 * r - 0.291 * g + 0.439 * b + 128,
            0.439 * r - 0.368 * g - 0.071 * b + 128,
        ]
        planes[1:] = [p.reshape(height // 2, 2, width // 2, 2).mean(axis=(1, 3)) for p in planes[1:]]
        return b"FRAME\n" + b"".join(np.clip(p, 0, 255).astype(np.uint8).tobytes() for p in planes)

    frames = {turn: frame(turn) for turn in (*turns, None)}
    with open(path, "wb") as f:
        f.write(f"YUV4MPEG2 W{width} H{height} F{FPS}:1 Ip A1:1 C420jpeg\n".encode())
        for turn in turns:
            f.write(frames[turn] * hold)
        f.write(frames[None] * gone)


def shoulder_in(size: int = 200, at=(60, 40)) -> np.ndarray:
    """Where `person_video`'s astronaut, not turned, has her right shoulder in the picture (pixels)."""
    return np.asarray(at, dtype=float) + np.asarray(RIGHT_SHOULDER, dtype=float) * size / 200


def camera_flags(video) -> list[str]:
    """Chromium's fake camera playing ``video``, allowed without asking."""
    return ["--use-fake-device-for-media-stream", f"--use-file-for-fake-video-capture={video}", "--use-fake-ui-for-media-stream"]


def page_notebook(home: Path, chunk_frames: int | None, delay_ms: float | None) -> Path:
    """The app's page as a notebook whose view sends ``chunk_frames`` at a time and plays them ``delay_ms``
    behind their arrival (None: as the app does)."""
    import nbformat

    settings = [f"bench.view.chunk_frames = {chunk_frames}"] * (chunk_frames is not None)
    settings += [f"bench.view.delay_ms = {delay_ms}"] * (delay_ms is not None)
    code = "\n".join(["import workbench as wb", "bench = wb.Workbench()", *settings, "bench"])
    path = home / "page.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(code)]), path)
    return path


def side_of(values, middle):
    return np.asarray(values) > middle


class Answers:
    """Where the target (the ball) and its joint (the hand) were drawn answering a target that arrived in the
    page: the first drawn frame from the arrival on with the ball across, and from there the first with the
    hand across (the middle is the target's own, between the places it swings between; the grip puts the
    hand on the target)."""

    def __init__(self, arrived, shown, joint_shown):
        self.arrived, self.shown, self.joint = (np.asarray(a, dtype=float).reshape(-1, 4) for a in (arrived, shown, joint_shown))
        middle = (self.arrived[:, 3].min() + self.arrived[:, 3].max()) / 2 if len(self.arrived) else 0.0
        self.arrived_side, self.shown_side, self.joint_side = (
            side_of(a[:, 3], middle) for a in (self.arrived, self.shown, self.joint)
        )

    def __len__(self):
        return min(len(self.arrived), len(self.shown))

    def drawn(self, a: int, want: bool):
        """The times the ball and the hand were first drawn across toward ``want`` after arrival ``a`` (None if never)."""
        d = np.flatnonzero((self.shown[:, 0] >= self.arrived[a, 0]) & (self.shown_side == want))
        if not len(d):
            return None
        h = np.flatnonzero((self.joint[:, 0] >= self.shown[d[0], 0]) & (self.joint_side == want))
        return self.shown[d[0], 0], self.joint[h[0], 0] if len(h) else None


def add_answer(parts, step, a, drawn) -> None:
    """Append one step's ball and hand (``drawn``, from `Answers.drawn`) to ``parts``, from ``step`` (ms) and
    the arrival's time ``a``."""
    ball, hand = drawn
    parts["drawing"].append(ball - a)
    parts["the ball drawn"].append(ball - step)
    if hand is not None:
        parts["the hand after the ball"].append(hand - ball)
        parts["the whole chain"].append(hand - step)


def medians(parts) -> dict:
    return {"steps": len(parts["the ball drawn"]), **{name: float(np.median(v)) if v else None for name, v in parts.items()}}


def chain(log, arrived, shown, joint_shown) -> dict:
    """The parts' times (ms) for every step of the person that the tracker saw; see the module's text."""
    log = np.asarray(log, dtype=float).reshape(-1, 5)
    answers = Answers(arrived, shown, joint_shown)
    seen = log[log[:, 4] >= MIN_SCORE]
    if len(seen) < 4 or len(answers) < 2:
        return {"steps": 0}
    arrived, arrived_side = answers.arrived, answers.arrived_side
    wrist_side = side_of(seen[:, 2], (seen[:, 2].min() + seen[:, 2].max()) / 2)
    # which target side goes with which wrist side: the one the target has most often settled on 300 ms
    # after a picture (the view logs a target only when it moves, so the first arrival after a picture in
    # a hold is already the next swing's)
    settled = np.searchsorted(arrived[:, 0], seen[:, 1] + 300, side="right") - 1
    ok = settled >= 0
    same = np.mean(wrist_side[ok] == arrived_side[settled[ok]]) >= 0.5
    parts = {name: [] for name in PARTS}
    for k in np.flatnonzero(wrist_side[1:] != wrist_side[:-1]) + 1:
        want = wrist_side[k] == same  # the target side that answers this step
        moved = (seen[k - 1, 0] + seen[k, 0]) / 2
        a = np.flatnonzero((arrived[:, 0] > seen[k, 1]) & (arrived_side == want))
        drawn = answers.drawn(a[0], want) if len(a) else None
        if drawn is None:
            continue
        parts["tracking"].append(seen[k, 1] - seen[k, 0])
        parts["to the kernel and back"].append(arrived[a[0], 0] - seen[k, 1])
        add_answer(parts, moved, arrived[a[0], 0], drawn)
    return medians(parts)


def sensor_chain(steps, arrived, shown, joint_shown) -> dict:
    """The parts' times (ms) for every turn of the simulated sensor: ``steps`` its times on the page's clock."""
    answers = Answers(arrived, shown, joint_shown)
    if len(answers) < 2:
        return {"steps": 0}
    arrived, arrived_side = answers.arrived, answers.arrived_side
    parts = {name: [] for name in PARTS if name != "tracking"}
    for step, following in zip(steps, [*steps[1:], np.inf]):
        before = np.flatnonzero(arrived[:, 0] <= step)
        within = np.flatnonzero((arrived[:, 0] > step) & (arrived[:, 0] < following))
        if not len(within) or not len(before):
            continue
        want = arrived_side[within[-1]]  # the side the target settled on after this turn
        if arrived_side[before[-1]] == want:
            continue  # the target did not cross
        a = within[arrived_side[within] == want][0]
        drawn = answers.drawn(a, want)
        if drawn is None:
            continue
        parts["to the kernel and back"].append(arrived[a, 0] - step)
        add_answer(parts, step, arrived[a, 0], drawn)
    return medians(parts)


def page_clock(page) -> float:
    """The page's clock (``performance.now()``, ms) less this process's monotonic one (ms), read where
    the round trip was shortest."""
    best = (np.inf, 0.0)
    for _ in range(30):
        before = time.monotonic()
        now = page.evaluate("performance.now()")
        after = time.monotonic()
        best = min(best, (after - before, now - 500 * (before + after)))
    return best[1]


def open_section(page, title):
    page.locator(".jupyter-widget-Collapse-header", has_text=title).click()
    return page.locator(".jupyter-widget-Collapse").filter(has=page.locator(".jupyter-widget-Collapse-header", has_text=title))


LIVE = "[window.__workbench_views[0].drawn, performance.now(), window.__workbench_sounds[0].underruns, window.__workbench_views[0].skipped, window.__workbench_views[0].late]"


def played(page, seconds: float) -> tuple:
    """`LIVE` before and after `watch`ing for ``seconds``, and what the view and the sound did meanwhile."""
    start = page.evaluate(LIVE)
    watched = watch(page, seconds)
    end = page.evaluate(LIVE)
    span = (end[1] - start[1]) / 1000
    return (
        start,
        end,
        {
            "view_fps": (end[0] - start[0]) / span,
            "underruns": end[2] - start[2],
            "view_skipped": end[3] - start[3],
            "view_late": end[4] - start[4],
            **watched,
            "seconds": span,
        },
    )


def watch(page, seconds: float) -> dict:
    """Every half second for ``seconds``: the sound's buffer (what is queued in the page: the live
    instrument's latency there) and the view's cushion (the least wait of the last second's frames)."""
    fills, cushions = [], []
    for _ in range(int(2 * seconds)):
        page.wait_for_timeout(500)
        fill, cushion = page.evaluate("[window.__workbench_sounds[0].fill, window.__workbench_views[0].cushion]")
        fills.append(1000 * fill)
        cushions.append(cushion)
    return {
        "sound_buffer_ms": float(np.median(fills)),
        "sound_buffer_max_ms": float(np.max(fills)),
        "view_cushion_ms": float(np.median(cushions)),
    }


VIEW = "(({arrived, shown, jointShown}) => ({arrived, shown, jointShown}))(window.__workbench_views[0])"


def page_threads(events) -> dict:
    """From a Chromium trace's events: the share of the time the page's thread (``CrRendererMain``) was in
    a task, and in the copy of the view's WebGL picture back from the GPU process (``GLES2::ReadPixels``:
    a browser that composites in software copies every drawn picture, and the page's thread waits for the
    drawing meanwhile; a message from the kernel that comes then waits too), that copy's mean ms, and the
    compositor's mean ms a frame of the page (``Display::DrawAndSwap``)."""
    names = {(e["pid"], e["tid"]): e["args"]["name"] for e in events if e.get("ph") == "M" and e.get("name") == "thread_name"}
    spans = [e for e in events if e.get("ph") == "X" and "dur" in e]
    if not spans:
        return {}
    total = max(e["ts"] + e["dur"] for e in spans) - min(e["ts"] for e in spans)

    def timed(thread, name):
        """The ``name`` events of ``thread`` (the busiest of that name, as a page's renderer is): their ms."""
        by = {}
        for e in spans:
            if e["name"] == name and names.get((e["pid"], e["tid"])) == thread:
                by.setdefault((e["pid"], e["tid"]), []).append(e["dur"] / 1000)
        return max(by.values(), key=sum, default=[])

    tasks, copies = timed("CrRendererMain", "ThreadControllerImpl::RunTask"), timed("CrRendererMain", "GLES2::ReadPixels")
    frames = timed("VizCompositorThread", "Display::DrawAndSwap")
    return {
        "page_thread_busy": sum(tasks) * 1000 / total,
        "page_thread_copying": sum(copies) * 1000 / total,
        "webgl_copy_ms": float(np.mean(copies)) if copies else None,
        "compositor_ms": float(np.mean(frames)) if frames else None,
    }


def trace_page(page, seconds: float = 3.0) -> dict:
    """`page_threads` of a trace of ``seconds`` (taken after the measured run: tracing slows the page)."""
    browser = page.context.browser
    browser.start_tracing(page=page, categories=["toplevel", "gpu", "viz", "cc"])
    page.wait_for_timeout(1000 * seconds)
    return page_threads(json.loads(browser.stop_tracing())["traceEvents"])


def camera_run(page, seconds: float) -> dict:
    """The camera panel started (the right wrist steering, mirrored), the tracker alone first (the dancer
    paused: no frames to draw, no sound), then the whole chain for ``seconds``."""
    open_section(page, "camera (your body steers)")
    page.locator(".workbench-camera-start").click()
    page.wait_for_function("window.__workbench_cameras[0].frames > 5", timeout=120_000)
    playing = open_section(page, "the recording (playhead)").locator(".widget-toggle-button")  # pause / play
    playing.click()  # paused
    alone = page.evaluate("[window.__workbench_cameras[0].frames, performance.now()]")
    page.wait_for_timeout(min(seconds, 10.0) * 1000)
    alone_end = page.evaluate("[window.__workbench_cameras[0].frames, performance.now(), window.__workbench_cameras[0].times]")
    playing.click()  # the dancer again
    page.wait_for_timeout(2000)
    start, end, figures = played(page, seconds)
    camera = page.evaluate("window.__workbench_cameras[0]")
    view = page.evaluate(VIEW)
    threads = trace_page(page)
    log = np.asarray(camera["log"], dtype=float).reshape(-1, 5)
    recent = log[(log[:, 0] >= start[1]) & (log[:, 0] <= end[1])]
    parts = chain(recent, view["arrived"], view["shown"], view["jointShown"])
    alone_fps = (alone_end[0] - alone[0]) / ((alone_end[1] - alone[1]) / 1000)
    return {
        **{key: parts.get(name) for name, key in PARTS.items()},
        "steps": parts["steps"],
        "tracking_fps": len(recent) / figures["seconds"],
        "tracker_alone_fps": alone_fps,
        "tracker_alone_ms": float(np.median(alone_end[2][-max(int(alone_end[0] - alone[0]), 1) :])),
        "tracked_share": float(np.mean(recent[:, 4] >= MIN_SCORE)) if len(recent) else 0.0,
        **figures,
        **threads,
        "backend": camera["backend"],
        "threads": camera["threads"],
    }


def sensor_run(page, sim, hold: float, seconds: float) -> dict:
    """The sensor panel connected to ``sim`` (which turns between two headings every ``hold`` s) and
    driving; each turn's time on the page's clock, then the parts as for the camera."""
    section = open_section(page, "sensor")
    section.locator("input[list]").fill(sim.port)
    section.get_by_role("button", name=re.compile("connect")).first.click()
    section.get_by_text(f"connected to {sim.port}").wait_for(timeout=20_000)
    section.get_by_role("checkbox", name=re.compile("sensor drives")).check()
    page.wait_for_timeout(2000)
    start, end, figures = played(page, seconds)
    shift = page_clock(page)
    view = page.evaluate(VIEW)
    threads = trace_page(page)
    began = 1000 * sim._started + shift  # the simulator's time 0 on the page's clock
    turns = [began + 1000 * hold * k for k in range(int((end[1] - began) / (1000 * hold)) + 1)]
    parts = sensor_chain(
        [t for t in turns if start[1] <= t <= end[1] - 1000 * hold], view["arrived"], view["shown"], view["jointShown"]
    )
    return {
        **{key: parts.get(name) for name, key in PARTS.items() if name != "tracking"},
        "steps": parts["steps"],
        **figures,
        **threads,
    }


def turning(hold: float, heading: float = 40.0):
    """A sensor's path: pointing ``heading``° to one side and the other of ahead, ``hold`` s each."""
    from workbench.devices.bno055 import euler_to_quat

    sides = [euler_to_quat(heading, 0.0, 0.0), euler_to_quat(360.0 - heading, 0.0, 0.0)]
    return lambda t: sides[int(t // hold) % 2]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--video", help="what the fake camera plays (.y4m or .mjpeg); default: the astronaut stepping")
    parser.add_argument("--sensor", action="store_true", help="the sensor's way instead: a simulated BNO055 turning")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument(
        "--chunk-frames", type=int, help="frames the view sends at a time (the app's: 1, DancerView's chunk_frames)"
    )
    parser.add_argument(
        "--delay-ms", type=float, help="how far behind their arrival the page plays them (the app's: 20, DancerView.delay_ms)"
    )
    args = parser.parse_args()
    home = Path(tempfile.mkdtemp(prefix="camera-latency-"))
    video = Path(args.video) if args.video else home / "person.y4m"
    if not args.video and not args.sensor:
        person_video(video)
    if args.chunk_frames is None and args.delay_ms is None:
        server = app_server(home)
    else:  # the app's page with the view's frames sent and played otherwise
        server = voila_server(home, page_notebook(home, args.chunk_frames, args.delay_ms))
    with contextlib.ExitStack() as stack:
        if args.sensor:
            from workbench.devices.bno055_sim import Bno055Simulator

            hold = 1.5
            sim = stack.enter_context(Bno055Simulator(orientation=turning(hold), calibration_seconds=0.5))
        url = stack.enter_context(server)
        page = stack.enter_context(chromium_page(home, extra_flags=() if args.sensor else camera_flags(video)))
        page.goto(url)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 50", timeout=120_000)
        page.locator(".workbench-sound-start").click()
        result = sensor_run(page, sim, hold, args.seconds) if args.sensor else camera_run(page, args.seconds)
    result.update(way="sensor" if args.sensor else "camera", chunk_frames=args.chunk_frames, delay_ms=args.delay_ms)
    report(result)
    return 0


def report(result: dict) -> None:
    """The parts, the rates, and last the JSON object of them."""
    moves = "turns of the sensor" if result["way"] == "sensor" else "steps of the person"
    print(f"{result['steps']} {moves} over {result['seconds']:.0f} s:")
    for name, key in PARTS.items():
        if key in result:
            value = result[key]
            print(f"  {name:24s} {'-' if value is None else f'{value:.0f} ms'} (median)")
    if result["way"] == "camera":
        print(
            f"tracking {result['tracking_fps']:.1f} pictures/s on {result['backend']} with {result['threads']} thread(s) "
            f"(alone, the dancer paused: "
            f"{result['tracker_alone_fps']:.1f}/s, {result['tracker_alone_ms']:.0f} ms a picture), the wrist found in "
            f"{100 * result['tracked_share']:.0f} % of pictures"
        )
    print(
        f"the view {result['view_fps']:.1f} frames/s ({result['view_skipped']} skipped: two due within one animation frame; "
        f"{result['view_late']} came after their turn), "
        f"its cushion {result['view_cushion_ms']:.0f} ms (median); the sound "
        f"{result['sound_buffer_ms']:.0f} ms queued (median, at most {result['sound_buffer_max_ms']:.0f}), "
        f"{result['underruns']} underruns"
    )
    if result.get("page_thread_busy") is not None:
        copy, compositor = (result[key] for key in ("webgl_copy_ms", "compositor_ms"))
        print(
            f"the page's thread in a task {100 * result['page_thread_busy']:.0f} % of the time, "
            f"{100 * result['page_thread_copying']:.0f} % in the copy of the view's picture "
            f"({'-' if copy is None else f'{copy:.1f}'} ms a frame); the compositor "
            f"{'-' if compositor is None else f'{compositor:.1f}'} ms a frame (a trace of 3 s after the run)"
        )
    print(json.dumps(result))


if __name__ == "__main__":
    sys.exit(main())
