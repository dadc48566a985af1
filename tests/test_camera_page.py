"""The camera in a real page (`puppeteer app`, Voila, headless Chromium): Chromium's fake camera plays a
video the test makes from a photograph of a person (scikit-image's astronaut), moved sideways and back,
then gone for a while. Started in the camera panel, the page tracks her (MoveNet on the WebAssembly
backend, its files sent by the kernel: nothing from another host), her wrist follows the picture, the
dancer reaches for the target she steers, and when she leaves the picture the reach is let go."""

import os
import shutil

import numpy as np
import pytest
from browser import CHROMIUM, app_server, chromium_page
from page_checks import until, view_stats

pytestmark = [pytest.mark.browser, pytest.mark.slow]

if not shutil.which(CHROMIUM):
    if os.environ.get("WORKBENCH_REQUIRE_BROWSER"):
        pytest.fail(f"{CHROMIUM} is missing and WORKBENCH_REQUIRE_BROWSER is set", pytrace=False)
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)

W, H, FPS = 320, 240, 30
SHIFTS = (-40, 0, 40, 0)  # px: where the photograph stands, 1.5 s each, then 3 s of no one
HOLD, GONE = 45, 90  # frames
WRIST = 10  # right_wrist among the 17 keypoints


def person_video(path) -> None:
    """A .y4m (4:2:0) of the astronaut standing at each of `SHIFTS` in turn, then an empty room."""
    from PIL import Image
    from skimage import data

    person = Image.fromarray(data.astronaut()).resize((200, 200))

    def frame(shift):
        room = Image.new("RGB", (W, H), (128, 128, 128))
        if shift is not None:
            room.paste(person, (60 + shift, 40))
        rgb = np.asarray(room, dtype=float)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        planes = [
            0.257 * r + 0.504 * g + 0.098 * b + 16,
            -0.148 * r - 0.291 * g + 0.439 * b + 128,
            0.439 * r - 0.368 * g - 0.071 * b + 128,
        ]
        planes[1:] = [p.reshape(H // 2, 2, W // 2, 2).mean(axis=(1, 3)) for p in planes[1:]]
        return b"FRAME\n" + b"".join(np.clip(p, 0, 255).astype(np.uint8).tobytes() for p in planes)

    frames = {shift: frame(shift) for shift in (*SHIFTS, None)}
    with open(path, "wb") as f:
        f.write(f"YUV4MPEG2 W{W} H{H} F{FPS}:1 Ip A1:1 C420jpeg\n".encode())
        for shift in SHIFTS:
            f.write(frames[shift] * HOLD)
        f.write(frames[None] * GONE)


def test_the_camera_steers_the_dancer_and_lets_go_when_no_one_is_there(tmp_path):
    video = tmp_path / "astronaut.y4m"
    person_video(video)
    flags = ["--use-fake-device-for-media-stream", f"--use-file-for-fake-video-capture={video}", "--use-fake-ui-for-media-stream"]
    with app_server(tmp_path) as url, chromium_page(tmp_path, extra_flags=flags) as page:
        page.goto(url)
        page.wait_for_function("window.__workbench_views && window.__workbench_views[0].drawn > 20", timeout=120_000)
        panel = page.locator(".workbench-panels")
        page.get_by_text("camera (your body steers)").click()
        assert "only where your joints are" in panel.inner_text()
        page.locator(".workbench-camera-start").click()
        page.wait_for_function("window.__workbench_cameras[0].frames > 5", timeout=90_000)
        camera = page.evaluate("window.__workbench_cameras[0]")
        assert camera["backend"] == "wasm"
        until(page, lambda: "following the right wrist" in panel.inner_text(), timeout=20)
        until(page, lambda: view_stats(page).get("targetsReceived"), timeout=10)  # the dancer reaches
        wrists, seen_gone = [], False
        for _ in range(80):  # 8 s: the loop of the video and then some
            page.wait_for_timeout(100)
            points = np.array(page.evaluate("window.__workbench_cameras[0].points")).reshape(17, 3)
            if points[WRIST, 2] >= 0.3:
                wrists.append(points[WRIST, 0])
            seen_gone |= "let go" in panel.inner_text() and not view_stats(page).get("targetsReceived")
        assert seen_gone, panel.inner_text()
        spread = np.percentile(wrists, 95) - np.percentile(wrists, 5)
        assert 50 <= spread <= 120, (spread, len(wrists))  # the picture moved 80 px side to side
        frames_per_s = 1000 / np.median(page.evaluate("window.__workbench_cameras[0].times"))
        print(f"tracking: {frames_per_s:.1f} frames/s, wrist seen in {len(wrists)} of 80 looks, spread {spread:.0f} px")
        assert page.away == [] and page.problems == [], (page.away, page.problems)
