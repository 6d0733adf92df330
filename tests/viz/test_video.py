"""Episode videos (viz/video.py): captioned frames, an H.264 MP4 where OpenCV encodes one, else a
GIF, written whole or not at all, and the capture set's episode video."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from autophoto.viz.video import CAPTION_H, caption_frames, h264_available, inline, write_video


def _views(n=4, h=48, w=64):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def test_caption_frames_scale_and_caption_every_view():
    views = _views()
    frames = caption_frames(views, [f"{k}: left30  {k / 10:.2f}" for k in range(4)], height=96)
    assert {f.shape for f in frames} == {(96 + CAPTION_H, 128, 3)}
    # the picture is the view scaled (nearest neighbour), the bar under it carries light text
    assert np.array_equal(frames[1][:96:2, ::2], views[1])
    bar = frames[1][96:]
    assert bar.max() > 200 and np.median(bar) < 40
    assert not np.array_equal(frames[0][96:], frames[3][96:])  # different captions
    with pytest.raises(ValueError, match="4 views but 3 captions"):
        caption_frames(views, ["a", "b", "c"])
    with pytest.raises(ValueError, match="H x W x 3 uint8"):
        caption_frames([np.zeros((8, 8), np.uint8)], ["x"])


def test_gif_holds_every_frame_at_the_asked_rate(tmp_path):
    frames = caption_frames(_views(5), [str(k) for k in range(5)], height=64)
    path = write_video(frames, tmp_path / "episode", fps=4, fmt="gif")
    assert path.name == "episode.gif"
    with Image.open(path) as im:
        assert im.n_frames == 5 and im.info["duration"] == 250 and im.info.get("loop") == 0
        im.seek(2)
        got = np.asarray(im.convert("RGB"))
    # GIF keeps 256 colours a frame: close to the frame, not byte-exact
    assert got.shape == frames[2].shape and np.abs(got.astype(int) - frames[2]).mean() < 12
    assert [p.name for p in tmp_path.iterdir()] == ["episode.gif"]  # no partial file left
    assert "data:image/gif;base64," in inline(path).data


def test_auto_picks_mp4_only_where_h264_encodes(tmp_path):
    frames = caption_frames(_views(3), ["a", "b", "c"], height=64)
    path = write_video(frames, tmp_path / "ep")
    assert path.suffix == (".mp4" if h264_available() else ".gif")
    if h264_available():
        import cv2

        cap = cv2.VideoCapture(str(path))
        assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 3
    else:
        with pytest.raises(RuntimeError, match="cannot encode H.264.*fmt='gif'"):
            write_video(frames, tmp_path / "x", fmt="mp4")
        assert not list(tmp_path.glob("*x*"))  # nothing half-written


def test_bad_video_arguments_are_refused(tmp_path):
    frames = caption_frames(_views(2), ["a", "b"])
    with pytest.raises(ValueError, match="fmt must be"):
        write_video(frames, tmp_path / "v", fmt="avi")
    with pytest.raises(ValueError, match="same size"):
        write_video([frames[0], frames[1][:-2]], tmp_path / "v", fmt="gif")
    with pytest.raises(ValueError, match="no frames"):
        write_video([], tmp_path / "v")
    with pytest.raises(ValueError, match="fps must be > 0"):
        write_video(frames, tmp_path / "v", fps=0)


@pytest.mark.slow
def test_capture_writes_the_episode_video(scorer, tmp_path):
    from conftest import CAPTURE_KEY as KEY
    from conftest import ScriptedAgent as _ScriptedAgent

    from autophoto.viz.capture import capture

    res = capture(*KEY, out=tmp_path / "cap", agent=_ScriptedAgent(), scorer=scorer, bank_cache=tmp_path,
                  bank_size=60, size=32, photo_size=64, html=False)
    video = tmp_path / "cap" / res["files"]["video"].split("/")[-1]
    assert video.name in ("episode.mp4", "episode.gif") and video.stat().st_size > 0
    saved = json.loads((tmp_path / "cap" / "result.json").read_text())
    if video.suffix == ".gif":
        with Image.open(video) as im:
            assert im.n_frames == len(saved["trajectory"])  # the start, each action's view, the capture
    res = capture(*KEY, out=tmp_path / "cap", agent=_ScriptedAgent(), scorer=scorer, bank_cache=tmp_path,
                  bank_size=60, size=32, photo_size=64, html=False, video=False)
    assert not list((tmp_path / "cap").glob("episode.*"))  # the set is replaced whole


def test_probing_for_h264_prints_nothing():
    import subprocess
    import sys

    code = "from autophoto.viz.video import h264_available as h; print(h(), h())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.split() in (["True", "True"], ["False", "False"])
    assert out.stderr == "", out.stderr  # OpenCV's and FFmpeg's own lines stay out of a notebook


def test_tile_clips_plays_clips_side_by_side_and_holds_ended_ones():
    from autophoto.viz.video import tile_clips

    a, b, c = _views(3), _views(1), _views(2)
    b = [np.full_like(b[0], 7)]
    out = tile_clips([a, b, c], ncols=2)
    assert len(out) == 3 and {f.shape for f in out} == {(96, 128, 3)}
    for t in range(3):
        assert np.array_equal(out[t][:48, :64], a[t])
        assert np.array_equal(out[t][:48, 64:], b[0])  # b ended after one frame: held
        assert np.array_equal(out[t][48:, :64], c[min(t, 1)])
        assert not out[t][48:, 64:].any()  # the empty cell stays black
    assert len(tile_clips([a, b], max_frames=2)) == 2
    with pytest.raises(ValueError, match="same size"):
        tile_clips([a, _views(2, h=32)])
    with pytest.raises(ValueError, match="no empty clip"):
        tile_clips([a, []])


def test_path_views_render_the_view_at_each_pose():
    from autophoto.viz.video import path_views
    from autophoto.world import make_scene
    from autophoto.world.navigation import Navigator

    scene = make_scene("apartments", 1000)
    p = Navigator(scene).sample_pose(np.random.default_rng(0))
    views = path_views(scene, [p, (p.x, p.y, p.yaw_deg), (p.x, p.y, p.yaw_deg + 180)], size=32)
    assert len(views) == 3 and {v.shape for v in views} == {(32, 32, 3)}
    assert np.array_equal(views[0], views[1])  # a Pose and its tuple are the same view
    assert not np.array_equal(views[0], views[2])  # turned round: another view
    with pytest.raises(ValueError, match="no poses"):
        path_views(scene, [])
