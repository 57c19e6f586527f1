"""Video writers of an animation: ``.mp4`` (H.264 through imageio-ffmpeg) and ``.gif``
(pillow), and the frames' progress bar. Each writer takes images (H, W, 3) uint8
with ``add`` and finishes the file on ``close``.
"""

from __future__ import annotations

import sys

import numpy as np

from flexdae.errors import InputError

from .checks import require


class _Mp4:
    def __init__(self, path, size, fps):
        ffmpeg = require("imageio_ffmpeg")
        W, H = size
        if W % 2 or H % 2:
            raise InputError(f"window_size {size}: an .mp4 needs even width and height")
        self.gen = ffmpeg.write_frames(
            str(path),
            (int(W), int(H)),
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            quality=8,
            macro_block_size=2,
            ffmpeg_log_level="error",
        )
        self.gen.send(None)

    def add(self, img):
        self.gen.send(np.ascontiguousarray(img[..., :3]))

    def close(self):
        self.gen.close()


class _Gif:
    def __init__(self, path, size, fps):
        self.iio = require("imageio.v3")
        self.path, self.fps, self.frames = path, fps, []

    def add(self, img):
        self.frames.append(np.asarray(img[..., :3]))

    def close(self):
        self.iio.imwrite(
            self.path, np.stack(self.frames), duration=1000.0 / self.fps, loop=0, plugin="pillow"
        )


def _progress(total, progress):
    show = sys.stderr.isatty() if progress is None else bool(progress)
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="frame", disable=not show, leave=False)
