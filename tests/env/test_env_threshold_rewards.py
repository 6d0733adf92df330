"""Threshold maths on hand-made banks, bank caching, and the reward terms and switches."""

from __future__ import annotations

import numpy as np
import pytest

import autophoto  # noqa: F401
from autophoto.env.rewards import RewardConfig
from autophoto.env.threshold import ThresholdError, ViewBank, build_bank, local_region, threshold
from autophoto.world import make_scene
from autophoto.world.navigation import Pose


def _line_bank(n=11):
    # samples on the x axis at x = 0..n-1, score = x
    poses = np.stack([np.arange(n), np.zeros(n), np.zeros(n)], axis=1)
    return ViewBank("test/0", "h", "s", poses, np.arange(n, dtype=float))


def test_knn_threshold_is_mean_plus_population_std():
    bank = _line_bank()
    tau = threshold(bank, Pose(0, 0, 0), rule="knn", k=3)  # nearest: x = 0, 1, 2
    s = np.array([0.0, 1.0, 2.0])
    assert tau == pytest.approx(s.mean() + s.std(ddof=0))
    assert tau != pytest.approx(s.mean() + s.std(ddof=1))
    assert threshold(bank, (10, 0, 0), k=2) == pytest.approx(9.5 + 0.5)


def test_radius_rule_and_its_degenerate_cases():
    bank = _line_bank()
    idx = local_region(bank, 5.0, 0.0, rule="radius", r=2.0)
    assert sorted(idx.tolist()) == [3, 4, 5, 6, 7]
    assert threshold(bank, (5, 0, 0), rule="radius", r=2.0, min_samples=5) == pytest.approx(5 + np.std([3, 4, 5, 6, 7]))
    with pytest.raises(ThresholdError, match="only 5 bank samples"):
        threshold(bank, (5, 0, 0), rule="radius", r=2.0, min_samples=6)
    far = threshold(bank, (100, 0, 0), rule="radius", r=2.0, fallback="knn", k=2)
    assert far == pytest.approx(9.5 + 0.5)  # explicit fallback to the nearest samples
    with pytest.raises(ThresholdError, match="holds only 11"):
        threshold(bank, (0, 0, 0), k=100)
    with pytest.raises(ValueError, match="unknown threshold rule"):
        threshold(bank, (0, 0, 0), rule="median")


def test_bank_validation_and_scene_stats():
    bank = _line_bank()
    assert bank.scene_mean == 5.0 and bank.scene_std == pytest.approx(np.arange(11).std())
    assert bank.scene_tau == pytest.approx(5.0 + np.arange(11).std())
    with pytest.raises(ValueError, match="poses but"):
        ViewBank("x", "h", "s", np.zeros((3, 3)), np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        ViewBank("x", "h", "s", np.zeros((1, 3)), [np.nan])


def test_bank_save_load_roundtrip_and_bad_files(tmp_path):
    bank = _line_bank()
    p = bank.save(tmp_path / "b.npz")
    back = ViewBank.load(p)
    assert np.array_equal(back.scores, bank.scores) and back.scorer_hash == "s"
    assert [f.name for f in tmp_path.iterdir()] == ["b.npz"]
    (tmp_path / "bad.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match="rebuild"):
        ViewBank.load(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError, match="autophoto bank build"):
        ViewBank.load(tmp_path / "none.npz")


def test_build_bank_caches_by_scene_and_scorer_hash(tmp_path):
    scene = make_scene("apartments", 1000)
    calls = []

    def mean_brightness(images):
        calls.append(len(images))
        return np.array([im.mean() for im in images])

    a = build_bank(scene, mean_brightness, "scorer-A", n=12, size=32, cache_dir=tmp_path, batch=5, progress=False)
    assert len(a) == 12 and calls == [5, 5, 2]
    b = build_bank(scene, mean_brightness, "scorer-A", n=12, size=32, cache_dir=tmp_path, progress=False)
    assert calls == [5, 5, 2] and np.array_equal(a.scores, b.scores)  # reused from disk
    build_bank(scene, mean_brightness, "scorer-B", n=12, size=32, cache_dir=tmp_path, progress=False)
    assert len(calls) == 4  # another scorer never reuses the bank
    assert len(list(tmp_path.glob("*.npz"))) == 2


def test_reward_terms_and_switches():
    cfg = RewardConfig()
    t = cfg.move_terms(5.0, 5.5, zeta=0, t=0)
    assert t == pytest.approx({"score_diff": 0.5, "exploration": 0.1, "time_penalty": 0.0})
    assert cfg.move(5.0, 5.5, zeta=10000, t=3) == pytest.approx(0.5 + 0.1 * 0.9999**10000 - 0.015)
    assert cfg.capture(6.0, 5.9) == 1.0 and cfg.capture(5.9, 5.9) == -1.0
    no_diff = RewardConfig(score_diff=False)
    assert no_diff.move(5.0, 9.0, 0, 0) == pytest.approx(0.1)
    no_expl = RewardConfig(exploration=False)
    assert no_expl.move(5.0, 5.0, 0, 2) == pytest.approx(-0.01)
    assert np.allclose(RewardConfig().exploration_schedule([0, 1]), [0.1, 0.1 * 0.9999])
    with pytest.raises(ValueError):
        RewardConfig(exploration_decay=1.5)
    with pytest.raises(ValueError, match="zeta and t"):
        cfg.move(0, 0, -1, 0)


@pytest.mark.slow
def test_bank_build_cli_prints_beat_rates(tmp_path, capsys):
    from autophoto import cli

    assert cli.main(["bank", "build", "--split", "apartments/test", "--n", "40", "--max-scenes", "1",
                     "--cache", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "| apartments/1000 | 40 |" in out and "%" in out
    assert len(list(tmp_path.glob("apartments-1000-*.npz"))) == 1
    assert cli.main(["bank", "build", "--split", "nope/x"]) == 2
