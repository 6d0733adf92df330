"""The command line and the matplotlib/meshcat figures built on the world."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import autophoto  # noqa: F401
from autophoto import cli
from autophoto.viz import figures
from autophoto.world import make_scene
from autophoto.world.navigation import Navigator
from autophoto.world.render import Renderer


def _server_pids():
    out = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cmd = open(f"/proc/{pid}/cmdline", "rb").read().replace(b"\0", b" ")
            except OSError:
                continue
            if b"meshcat-server" in cmd or b"meshcat.servers" in cmd or b"_meshcat_server" in cmd:
                out.append(int(pid))
    return set(out)


@pytest.mark.slow
def test_gallery_cli_writes_png(tmp_path, capsys):
    out = tmp_path / "g.png"
    assert cli.main(["scenes", "gallery", "--family", "lofts", "--seeds", "2000-2001", "--out", str(out),
                     "--views", "2", "--size", "64"]) == 0
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(out.resolve()) in capsys.readouterr().out


@pytest.mark.slow
def test_show_cli_writes_offline_html_and_leaves_no_server(tmp_path):
    before = _server_pids()
    html = tmp_path / "s.html"
    assert cli.main(["scenes", "show", "--family", "lofts", "--seed", "2003", "--html", str(html),
                     "--steps", "5"]) == 0
    text = html.read_text()
    assert len(text) > 200_000
    assert "<script src=\"http" not in text and "href=\"http" not in text
    assert _server_pids() - before == set()


def test_info_json_matches_metadata(capsys):
    assert cli.main(["scenes", "info", "--family", "apartments", "--seed", "5", "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta == json.loads(json.dumps(make_scene("apartments", 5).metadata()))
    assert {r["name"] for r in meta["rooms"]} >= {"living room"}


@pytest.mark.slow
def test_bench_render_prints_table(capsys):
    assert cli.main(["bench", "render", "--sizes", "32", "--min-time", "0.01", "--no-baseline"]) == 0
    out = capsys.readouterr().out
    assert "| apartments/1 |" in out and "32x32" in out


def test_bad_family_is_a_clear_usage_error():
    r = subprocess.run([sys.executable, "-m", "autophoto.cli", "scenes", "gallery", "--family", "castles"],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert "unknown scene family 'castles'" in r.stderr and "apartments" in r.stderr


def test_bad_seed_list_is_a_clear_usage_error():
    r = subprocess.run([sys.executable, "-m", "autophoto.cli", "scenes", "gallery", "--seeds", "7-2"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "bad seed list" in r.stderr


@pytest.mark.slow
def test_demo_writes_everything(tmp_path, capsys):
    assert cli.main(["tour", "--out", str(tmp_path), "--steps", "4"]) == 0
    printed = capsys.readouterr().out
    for name in ("gallery.png", "tour_filmstrip.png", "tour_map.png", "tour.html"):
        assert (tmp_path / name).stat().st_size > 1000
        assert name in printed


def test_topdown_map_draws_rooms_furniture_and_path():
    scene = make_scene("apartments", 2)
    nav = Navigator(scene)
    rng = np.random.default_rng(0)
    poses = [nav.sample_pose(rng) for _ in range(3)]
    ax = figures.topdown_map(scene, nav, poses=poses, path=poses)
    texts = {t.get_text() for t in ax.texts}
    assert {r.name for r in scene.rooms} <= texts
    n_blocking = sum(1 for o in scene.objects if o.footprint is not None)
    assert len(ax.patches) >= n_blocking + len(poses)
    import matplotlib.pyplot as plt

    plt.close("all")


def test_filmstrip_and_view_panels():
    import matplotlib.pyplot as plt

    scene = make_scene("apartments", 2)
    with Renderer(scene, 48, 32) as r:
        v = r.render((*scene.rooms[0].center, 0))
        fig = figures.filmstrip([v, v.rgb, v.rgb], ["a", "b", "c"], ncols=2)
        assert len(fig.axes) == 4 and fig.axes[0].get_title() == "a"
        fig2 = figures.view_panels(v)
        assert len(fig2.axes) >= 3
        with pytest.raises(ValueError, match="needs a View"):
            figures.view_panels(r.render((*scene.rooms[0].center, 0), depth=False))
    with pytest.raises(ValueError, match="expected \\(H, W, 3\\)"):
        figures.filmstrip([np.zeros((4, 4))])
    with pytest.raises(ValueError, match="at least one"):
        figures.filmstrip([])
    plt.close("all")


@pytest.mark.slow
def test_gallery_pick_furnished_prefers_furniture():
    import matplotlib.pyplot as plt

    scene = make_scene("apartments", 6)
    nav = Navigator(scene)

    def _showcase(v):  # furniture in view, not a close-up (the picker's documented rule)
        return figures.furnished_share(v) * float((v.depth > 1.2).mean())

    def shown(fig):  # the poses a gallery shows, from its titles "(x, y, yaw°)"
        titles = [ax.get_title() for ax in fig.axes[:2]]
        return [tuple(float(v) for v in t.strip("()°").replace("°", "").split(", ")) for t in titles]

    picked = shown(figures.scene_gallery([scene], n_views=2, size=48, progress=False, candidates=3))
    first = shown(figures.scene_gallery([scene], n_views=2, size=48, progress=False, pick="random"))
    with Renderer(scene, 48, 48) as r:  # the 6 candidates the furnished pick drew, best first
        rng = np.random.default_rng([0, scene.seed])
        cands = [nav.sample_pose(rng) for _ in range(6)]
        score = {(p.x, p.y, float(p.yaw_deg)): _showcase(r.render(p)) for p in cands}
    ranked = sorted(score, key=lambda k: -score[k])
    assert first == list(score)[:2]  # random shows the first draws
    assert picked == ranked[:2] and score[picked[-1]] > score[ranked[-1]]
    assert sum(score[p] for p in picked) > sum(score[p] for p in first)
    with pytest.raises(ValueError, match="pick"):
        figures.scene_gallery([scene], pick="best")
    plt.close("all")


def test_save_figure_is_atomic_and_readable(tmp_path):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1])
    p = figures.save_figure(fig, tmp_path / "sub" / "f.png")
    assert p.exists() and oct(p.stat().st_mode & 0o777) == "0o644"
    assert [f.name for f in p.parent.iterdir()] == ["f.png"]
    plt.close("all")


@pytest.mark.slow
def test_bench_train_times_one_worker_against_two_sharing_the_threads(tmp_path):
    from autophoto.bench import bench_train, format_train

    tiny = {"n_envs": 2, "n_steps": 32, "n_minibatches": 2, "n_epochs": 1}
    rows = bench_train((1, 2), steps=192, threads=2, n_scenes=1, bank_cache=tmp_path, bank_size=40,
                       progress=False, overrides=tiny)
    assert [(r["workers"], r["threads_each"]) for r in rows] == [(1, 2), (2, 1)]
    assert rows[0]["ratio"] == 1.0 and len(rows[1]["steps_per_s_each"]) == 2
    assert all(x > 0 for r in rows for x in r["steps_per_s_each"]) and rows[0]["rollouts_timed"] == [2]
    assert rows[1]["steps_per_s"] == pytest.approx(sum(rows[1]["steps_per_s_each"]), rel=1e-2)
    assert "| 2 x 1 |" in format_train(rows)
    with pytest.raises(ValueError, match="worker counts between 1 and 2"):
        bench_train((3,), threads=2, bank_cache=tmp_path)
