"""Recording a live performance so that nothing is lost: files that are valid at every moment.

`LiveRecorder` writes, into one folder, the generated motion (``motion.bvh``), the sound
(``audio.wav``), the control timeline (``session.json``) and, when a camera steered, what it tracked
(``landmarks.csv``: keypoints, never pictures) while the engine runs. Every ``every``
seconds each file is brought up to date and synced to disk: the BVH's frame count and the WAV's sizes
are fixed-width fields rewritten in place after the new frames or samples are written (a reader of a
file cut short meanwhile sees the frames it counts, and ignores the few lines after them), and the
session is replaced atomically. A crash or a killed kernel leaves all three readable, up to the last
flush.
"""

from __future__ import annotations

import json
import os
import struct
import threading
import time
from pathlib import Path

import numpy as np

from ..engine.background import Background
from ..engine.camera import KEYPOINTS, as_keypoints
from ..instrument.instrument import pcm16
from ..motion.bvh import bvh_frame_lines, bvh_hierarchy
from .session import SessionRecorder

__all__ = ["BvhStream", "LandmarkStream", "LiveRecorder", "WavStream"]


def _sync(f) -> None:
    f.flush()
    os.fsync(f.fileno())


class BvhStream:
    """A BVH file that grows frame by frame; ``Frames:`` is rewritten at every `flush`."""

    COUNT_WIDTH = 12

    def __init__(self, path, skeleton, fps: float):
        self.skeleton, self.frames = skeleton, 0
        self._file = open(path, "w+", newline="\n")
        head = "\n".join(bvh_hierarchy(skeleton) + ["MOTION", "Frames: "])
        self._file.write(head)
        self._count_at = self._file.tell()
        self._file.write(f"{0:<{self.COUNT_WIDTH}d}\nFrame Time: {1.0 / fps:.8f}\n")
        _sync(self._file)

    def flush(self, rotations, root_positions) -> None:
        """Append frames ``(n, J, 4)``, ``(n, 3)`` and make the file count them."""
        if len(rotations):
            self._file.seek(0, os.SEEK_END)
            self._file.write(bvh_frame_lines(self.skeleton, rotations, root_positions))
            _sync(self._file)
            self.frames += len(rotations)
        self._file.seek(self._count_at)
        self._file.write(f"{self.frames:<{self.COUNT_WIDTH}d}")
        _sync(self._file)

    def close(self) -> None:
        self._file.close()


class WavStream:
    """A 16-bit PCM WAV file that grows block by block; its RIFF and data sizes are rewritten at every `flush`."""

    def __init__(self, path, sample_rate: int = 48_000, channels: int = 2):
        self.channels, self.samples = channels, 0
        self._file = open(path, "w+b")
        block = 2 * channels
        self._file.write(
            b"RIFF"
            + struct.pack("<I", 36)
            + b"WAVE"
            + b"fmt "
            + struct.pack("<IHHIIHH", 16, 1, channels, sample_rate, sample_rate * block, block, 16)
            + b"data"
            + struct.pack("<I", 0)
        )
        _sync(self._file)

    def flush(self, audio) -> None:
        """Append ``audio (n, channels)`` in [−1, 1] and make the header count it."""
        data = pcm16(audio).tobytes() if len(audio) else b""
        if data:
            self._file.seek(0, os.SEEK_END)
            self._file.write(data)
            _sync(self._file)
            self.samples += len(audio)
        size = self.samples * 2 * self.channels
        self._file.seek(4)
        self._file.write(struct.pack("<I", 36 + size))
        self._file.seek(40)
        self._file.write(struct.pack("<I", size))
        _sync(self._file)

    def close(self) -> None:
        self._file.close()


class LandmarkStream:
    """The camera's keypoints as a CSV file that grows row by row: a tracked picture a row, its time (s
    since the take began), the take's frame then, and the 17 COCO keypoints' x, y (the picture's pixels)
    and confidence, as `CameraPuppeteer.on_landmarks` takes them (``np.loadtxt(path, delimiter=",",
    skiprows=1)``)."""

    def __init__(self, path):
        self.rows = 0
        self._file = open(path, "w", newline="\n")
        names = [f"{k}_{axis}" for k in KEYPOINTS for axis in ("x", "y", "score")]
        self._file.write(",".join(["time_s", "frame", *names]) + "\n")
        _sync(self._file)

    def flush(self, rows) -> None:
        """Append ``rows``: (time, frame, points (17, 3)) each."""
        for t, frame, points in rows:
            self._file.write(f"{t:.4f},{frame}," + ",".join(f"{v:.6g}" for v in points.reshape(-1)) + "\n")
        _sync(self._file)
        self.rows += len(rows)

    def close(self) -> None:
        self._file.close()


class LiveRecorder(Background):
    """Records ``engine``'s performance into ``folder``: motion.bvh, session.json, audio.wav when ``sound``
    (a `LiveSound`) is given, and landmarks.csv once a camera's frames come (`on_landmarks`) — written
    incrementally, flushed every ``every`` seconds. With ``listen=False`` the caller hands it the frames
    (`on_frame`), so that one listener feeds both the motion and the sound it records, frame for frame."""

    thread_name = "workbench-recorder"
    join_timeout = None  # the last flush must not run beside one still writing

    def __init__(self, engine, folder, sound=None, every: float = 1.0, listen: bool = True):
        self.engine, self.folder, self.sound, self.every = engine, Path(folder), sound, every
        self.folder.mkdir(parents=True, exist_ok=True)
        motion = engine.motion
        self.bvh = BvhStream(self.folder / "motion.bvh", motion.skeleton, motion.fps)
        self.wav = WavStream(self.folder / "audio.wav", sound.sample_rate) if sound is not None else None
        self.session = SessionRecorder(engine)
        self.landmarks: LandmarkStream | None = None  # made with the first camera frame
        self._began = time.monotonic()
        self._count = 0  # frames recorded so far, flushed or not: a camera frame's place in the take
        self._frames: list[np.ndarray] = []
        self._audio: list[np.ndarray] = []
        self._seen: list[tuple] = []
        self._lock = threading.Lock()
        super().__init__()
        if listen:
            engine.add_listener(self.on_frame)
        if sound is not None:
            sound.taps.append(self.on_audio)
        self.start()

    def on_frame(self, index, rotations, positions) -> None:
        with self._lock:
            self._frames.append(rotations)
            self._count += 1

    def on_audio(self, audio) -> None:
        with self._lock:
            self._audio.append(audio)

    def on_landmarks(self, points, t: float) -> None:
        """A camera's frame: 17 × (x, y, confidence), taken at ``t`` (s, the kernel's monotonic clock)."""
        points = as_keypoints(points)
        with self._lock:
            self._seen.append((t - self._began, self._count, points))

    def flush(self) -> None:
        """Write what came since the last flush, and sync every file."""
        with self._lock:
            frames, self._frames = self._frames, []
            audio, self._audio = self._audio, []
            seen, self._seen = self._seen, []
        height = float(np.median(self.engine.motion.root_positions[:, 1]))
        rotations = np.array(frames).reshape(-1, self.engine.motion.skeleton.n_joints, 4)
        root = np.zeros((len(rotations), 3))
        root[:, 1] = height  # the dancer stays on the instrument's axis, at the recording's height
        self.bvh.flush(rotations, root)
        if self.wav is not None:
            self.wav.flush(np.concatenate(audio) if audio else np.zeros((0, 2)))
        if seen:
            if self.landmarks is None:
                self.landmarks = LandmarkStream(self.folder / "landmarks.csv")
            self.landmarks.flush(seen)
        temporary = self.folder / "session.json.tmp"
        temporary.write_text(json.dumps(self.session.to_dict(), indent=1) + "\n")
        os.replace(temporary, self.folder / "session.json")

    def _run(self) -> None:
        while not self._stop.wait(self.every):
            self.flush()

    def stop(self) -> None:
        """Stop recording; the files are complete."""
        self.engine.remove_listener(self.on_frame)
        if self.sound is not None and self.on_audio in self.sound.taps:
            self.sound.taps.remove(self.on_audio)
        super().stop()

    def _stopped(self) -> None:  # the flushing thread has ended: the last flush, and the files closed
        self.session.stop()
        self.flush()
        self.bvh.close()
        for stream in (self.wav, self.landmarks):
            if stream is not None:
                stream.close()
