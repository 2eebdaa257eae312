"""Encoding frames (RGB images) as an endless GIF or an H.264 MP4; the last frame is held.

MP4 goes through the ffmpeg binary that the imageio-ffmpeg wheel ships, so it needs nothing
installed on the machine.
"""

from __future__ import annotations

from collections.abc import Iterable
from itertools import chain
from pathlib import Path

import imageio_ffmpeg
import numpy as np
from PIL import Image

HOLD = 1.0
"""s the last frame of an animation stays."""


def hold_frames(fps: int) -> int:
    """How many times an MP4 repeats its last frame to hold it HOLD seconds at `fps`."""
    return round(fps * HOLD)


def write_gif(images: Iterable[np.ndarray], path: Path, fps: int) -> None:
    """An endless GIF of RGB images (h, w, 3) uint8 at `fps`; its last frame stays HOLD s."""
    frames = [
        Image.fromarray(image).convert("P", palette=Image.Palette.ADAPTIVE) for image in images
    ]
    durations = [round(1000 / fps)] * len(frames)
    durations[-1] = round(1000 * HOLD)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=durations, loop=0)


def write_mp4(images: Iterable[np.ndarray], path: Path, fps: int) -> None:
    """An H.264 MP4 (yuv420p) of RGB images (h, w, 3) uint8 with even sides, at `fps`; the
    last image is repeated hold_frames(fps) times."""
    images = iter(images)
    first = next(images)
    height, width = first.shape[:2]
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        macro_block_size=2,
        ffmpeg_log_level="error",
    )
    writer.send(None)  # start ffmpeg
    try:
        for last in chain([first], images):
            writer.send(np.ascontiguousarray(last))
        for _ in range(hold_frames(fps)):
            writer.send(np.ascontiguousarray(last))
    finally:
        writer.close()
