"""Stick-figure pictures and animations of a motion (needs matplotlib: the ``[docs]`` extra).

Drawn in the dancer's frontal plane — +Z (the dancer's right) to the right of the picture, +Y up — or
from its side (+X, its forward, to the right), in cm relative to the root. An animation is written as GIF (Pillow) or
MP4 (ffmpeg, where it is installed), chosen by the file's suffix.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ..errors import ExportError

__all__ = ["VIEWS", "draw_stick", "pyplot", "save_animation"]


def pyplot():
    try:
        import matplotlib
    except ImportError:
        raise ExportError("drawing needs matplotlib: pip install 'puppeteering-workbench[docs]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: the picture's horizontal axis in each view: the dancer's right (+Z) from the front, its forward (+X) from the side
VIEWS = {"front": 2, "side": 0}


def draw_stick(
    ax,
    positions: np.ndarray,
    skeleton,
    colour="0.2",
    mark: str | None = "right_hand",
    box: str | None = None,
    ball=None,
    view: str = "front",
):
    """Draw one pose ``(P, 3)`` on a matplotlib axis; returns the line artists (bones, then the mark).

    As the paper draws its panels: ``box`` names the controlled joint, whose bone (to its first child) is
    drawn as a red box, and ``ball`` is a target (x, y, z) cm drawn as a red ball; ``view`` is "front"
    or "side" (`VIEWS`)."""
    h = VIEWS[view]
    lines = [
        ax.plot([positions[p, h], positions[i, h]], [positions[p, 1], positions[i, 1]], "-", color=colour, lw=2)[0]
        for i, p in enumerate(skeleton.parents)
        if p >= 0
    ]
    if mark is not None:
        point = skeleton.index(mark)
        lines.append(ax.plot(positions[point, h], positions[point, 1], "o", color="tab:red", ms=5)[0])
    if box is not None:
        joint = skeleton.index(box)
        child = skeleton.parents.index(joint)
        ax.plot(
            [positions[joint, h], positions[child, h]],
            [positions[joint, 1], positions[child, 1]],
            "-",
            color="red",
            alpha=0.45,
            lw=9,
            solid_capstyle="butt",
        )
    if ball is not None:
        ax.plot(ball[h], ball[1], "o", color="red", ms=11, alpha=0.8)
    ax.set_xlim(-100, 100)
    ax.set_ylim(-130, 130 if ball is not None else 110)
    ax.set_aspect("equal")
    ax.axis("off")
    return lines


def save_animation(positions: np.ndarray, skeleton, path, fps: float = 50.0, every: int = 2) -> Path:
    """Animate positions ``(frames, P, 3)`` into ``path`` (.gif or .mp4), drawing every ``every``-th frame."""
    path = Path(path)
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise ExportError(f"{path}: an animation is written as .gif or .mp4")
    if path.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise ExportError(f"{path}: MP4 needs ffmpeg on the PATH (sudo apt-get install ffmpeg); GIF does not")
    plt = pyplot()
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    frames = np.asarray(positions)[::every]
    fig, ax = plt.subplots(figsize=(3.2, 3.6))
    lines = draw_stick(ax, frames[0], skeleton)
    bones = [(i, p) for i, p in enumerate(skeleton.parents) if p >= 0]
    mark = skeleton.index("right_hand")

    def update(k):
        pose = frames[k]
        for line, (i, p) in zip(lines, bones):
            line.set_data([pose[p, 2], pose[i, 2]], [pose[p, 1], pose[i, 1]])
        lines[-1].set_data([pose[mark, 2]], [pose[mark, 1]])
        return lines

    animation = FuncAnimation(fig, update, frames=len(frames), interval=1000 * every / fps, blit=True)
    rate = fps / every
    writer = PillowWriter(fps=rate) if path.suffix.lower() == ".gif" else FFMpegWriter(fps=rate)
    try:
        animation.save(path, writer=writer, dpi=80)
    finally:
        plt.close(fig)
    return path
