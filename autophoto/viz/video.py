"""Watchable episodes: a first-person video of the views an agent saw, each frame captioned with
its step, action and score.

:func:`write_video` writes an MP4 (H.264) where the installed OpenCV can encode one, else an
animated GIF (Pillow): the pip wheels of opencv-python-headless carry no H.264 encoder, and a
browser or a notebook plays H.264 MP4 and GIF, not MPEG-4 part 2. Both play inline in
JupyterLab (:func:`inline`) and in a README.

    frames = caption_frames(views, captions)
    path = write_video(frames, "out/episode")          # out/episode.mp4 or out/episode.gif
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._io import temp_name
from ..errors import InputError, OperationError

#: frames a second of an episode video: slow enough to read each caption
VIDEO_FPS = 2.0
#: the height a frame is scaled to (nearest neighbour) before its caption is drawn
VIDEO_HEIGHT = 256
CAPTION_H = 28  # pixels of the caption bar under each frame


def caption_frames(views: Sequence[np.ndarray], captions: Sequence[str], height: int = VIDEO_HEIGHT) -> list:
    """Each view (H x W x 3 uint8) scaled to ``height`` px with its caption in a dark bar under
    it; every frame of the result has the same size (the first view's aspect)."""
    import cv2

    if len(views) != len(captions):
        raise InputError(f"{len(views)} views but {len(captions)} captions: give one caption a view")
    if not len(views):
        raise InputError("no views to make a video of")
    h0, w0 = np.asarray(views[0]).shape[:2]
    width = int(round(w0 * height / h0)) // 2 * 2  # even sizes: what video encoders ask for
    out = []
    for view, text in zip(views, captions):
        v = np.asarray(view)
        if v.ndim != 3 or v.shape[2] != 3 or v.dtype != np.uint8:
            raise InputError(f"a view must be an H x W x 3 uint8 image, got {v.shape} {v.dtype}")
        img = cv2.resize(v, (width, height), interpolation=cv2.INTER_NEAREST)
        bar = np.full((CAPTION_H, width, 3), 24, np.uint8)
        scale = 0.5
        while scale > 0.3 and cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0] > width - 8:
            scale -= 0.05
        cv2.putText(bar, text, (4, CAPTION_H - 9), cv2.FONT_HERSHEY_SIMPLEX, scale, (240, 240, 240), 1,
                    cv2.LINE_AA)
        out.append(np.ascontiguousarray(np.concatenate([img, bar], axis=0)))
    return out


def path_views(scene, poses: Sequence, size: int = 128) -> list:
    """The first-person view (``size`` x ``size`` RGB) at each pose of a path (``Pose`` or
    ``(x, y, heading)``), rendered offscreen: for episodes whose records keep only the poses."""
    from autophoto.world.navigation import Pose
    from autophoto.world.render import Renderer

    if not len(poses):
        raise InputError("no poses to render")
    with Renderer(scene, size, size) as r:
        return [r.render(p if isinstance(p, Pose) else Pose(*p)).rgb for p in poses]


def tile_clips(clips: Sequence[Sequence[np.ndarray]], ncols: int = 3, max_frames: int | None = None) -> list:
    """Several clips (each a list of equal-sized frames, e.g. from :func:`caption_frames`) played
    side by side in a grid of ``ncols`` columns: frame ``t`` of the result shows frame ``t`` of
    every clip, a clip that has ended holding its last frame, an empty cell staying black. At
    most ``max_frames`` frames (None: the longest clip's length)."""
    clips = [list(c) for c in clips]
    if not clips or any(not c for c in clips):
        raise InputError("tile_clips needs at least one clip, and no empty clip")
    if ncols < 1:
        raise InputError(f"ncols must be >= 1, got {ncols}")
    shape = np.asarray(clips[0][0]).shape
    if any(np.asarray(f).shape != shape for c in clips for f in c):
        raise InputError("every frame of every clip must have the same size (use caption_frames)")
    n = max(len(c) for c in clips) if max_frames is None else min(max(len(c) for c in clips), max_frames)
    ncols = min(ncols, len(clips))
    nrows = -(-len(clips) // ncols)
    h, w = shape[:2]
    out = []
    for t in range(n):
        grid = np.zeros((nrows * h, ncols * w, 3), np.uint8)
        for i, c in enumerate(clips):
            r, q = divmod(i, ncols)
            grid[r * h:(r + 1) * h, q * w:(q + 1) * w] = c[min(t, len(c) - 1)]
        out.append(grid)
    return out


@functools.cache
def h264_available() -> bool:
    """Whether this OpenCV can write H.264 MP4 (an ``avc1`` VideoWriter opens); probed once a
    process, with OpenCV's and FFmpeg's logs silenced meanwhile, so that a missing encoder is an
    answer, not lines of errors in a notebook's output."""
    import os
    import tempfile

    import cv2

    level, env = cv2.utils.logging.getLogLevel(), os.environ.get("OPENCV_FFMPEG_LOGLEVEL")
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    os.environ["OPENCV_FFMPEG_LOGLEVEL"] = "-8"  # AV_LOG_QUIET
    try:
        with tempfile.TemporaryDirectory() as tmp:
            w = cv2.VideoWriter(str(Path(tmp) / "probe.mp4"), cv2.VideoWriter_fourcc(*"avc1"), 2, (16, 16))
            ok = w.isOpened()
            w.release()
    finally:
        cv2.utils.logging.setLogLevel(level)
        if env is None:
            os.environ.pop("OPENCV_FFMPEG_LOGLEVEL", None)
        else:
            os.environ["OPENCV_FFMPEG_LOGLEVEL"] = env
    return bool(ok)


def write_video(frames: Sequence[np.ndarray], stem, fps: float = VIDEO_FPS, fmt: str = "auto") -> Path:
    """Write ``frames`` (equal-sized H x W x 3 uint8 RGB) to ``stem`` + ``.mp4`` (H.264) or
    ``.gif``; ``fmt``: 'auto' (MP4 where :func:`h264_available`, else GIF), 'mp4' or 'gif'.
    Written to a temporary name in the same folder and renamed, so a reader never sees half a
    file. Returns the path written."""
    if fmt not in ("auto", "mp4", "gif"):
        raise InputError(f"fmt must be 'auto', 'mp4' or 'gif', got {fmt!r}")
    if not len(frames):
        raise InputError("no frames to write")
    if not fps > 0:
        raise InputError(f"fps must be > 0, got {fps!r}")
    shape = np.asarray(frames[0]).shape
    if any(np.asarray(f).shape != shape for f in frames):
        raise InputError("every frame of a video must have the same size (use caption_frames)")
    if fmt == "auto":
        fmt = "mp4" if h264_available() else "gif"
    stem = Path(stem)
    path = stem.with_name(stem.name + "." + fmt) if stem.suffix not in (".mp4", ".gif") else stem.with_suffix("." + fmt)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(temp_name("tmp", path.name))  # marked, and of the same suffix (the encoder's format)
    try:
        if fmt == "mp4":
            import cv2

            h, w = shape[:2]
            wr = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"avc1"), float(fps), (w, h))
            if not wr.isOpened():
                raise OperationError("this OpenCV cannot encode H.264 MP4; use fmt='gif' (or 'auto')")
            for f in frames:
                wr.write(np.ascontiguousarray(np.asarray(f)[:, :, ::-1]))  # OpenCV wants BGR
            wr.release()
        else:
            from PIL import Image

            imgs = [Image.fromarray(np.asarray(f)) for f in frames]
            imgs[0].save(tmp, format="GIF", save_all=True, append_images=imgs[1:], loop=0,
                         duration=int(round(1000 / fps)), optimize=False)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def inline(path, width: int = 384):
    """The video at ``path`` for a notebook cell's output (an ``<video>`` for MP4, an image for
    a GIF), embedded, so the saved notebook still plays it."""
    import base64

    from IPython.display import HTML

    path = Path(path)
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    if path.suffix == ".mp4":
        return HTML(f'<video width="{width}" controls autoplay loop muted>'
                    f'<source src="data:video/mp4;base64,{data}" type="video/mp4"></video>')
    return HTML(f'<img width="{width}" src="data:image/gif;base64,{data}"/>')


__all__ = ["VIDEO_FPS", "caption_frames", "path_views", "tile_clips", "h264_available", "write_video", "inline"]
