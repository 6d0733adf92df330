"""Table III's grid (evaluation/ablate.py): each variant's overrides reach its agent, the grid
refuses another configuration, and a tiny grid trains, evaluates from the same starts, continues
where it stopped and writes table3.json / table3.md beside the paper's rows."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autophoto.agents import ppo
from autophoto.env.config import EnvConfig
from autophoto.errors import RunConfigError, RunExistsError
from autophoto.evaluation import ablate as A
from autophoto.evaluation.names import PAPER_TABLE_III

TINY = dict(n_envs=2, n_steps=16, n_minibatches=2, n_epochs=1, milestones=(), checkpoint_minutes=60.0,
            env=EnvConfig(bank_size=60, size=32, max_actions=12, scenes=(("apartments", 1000),)))


def _cfg(steps=64, env=None, **kw):
    """A tiny grid: ``steps`` a point, ``env`` settings of its agent's env."""
    agent = ppo.preset("cpu", total_steps=steps, **TINY)
    base = dict(agent=agent.with_env(env) if env else agent, splits=("apartments/1001",), episodes_per_scene=2,
                spread_seed=None)
    base.update(kw)
    return A.AblationConfig(**base)


def test_every_variant_changes_exactly_its_fields():
    cfg = A.AblationConfig()
    full = A.agent_config(cfg, "full", 0)
    assert full.total_steps == A.ABLATION_STEPS and (full.lstm, full.env.features, full.env.n_actions) == (
        True, "multi", 9)
    assert full == cfg.agent  # the grid's agent, at its seed

    def knobs(a):
        return {"score_diff": a.env.reward.score_diff, "exploration": a.env.reward.exploration, "lstm": a.lstm,
                "features": a.env.features, "n_actions": a.env.n_actions}

    want = {"no-score-diff-exploration": {"score_diff": False, "exploration": False},
            "no-score-diff": {"score_diff": False}, "no-exploration": {"exploration": False},
            "no-lstm": {"lstm": False}, "last-layer": {"features": "last"}, "five-actions": {"n_actions": 5}}
    for name, fields in want.items():
        a, b = knobs(A.agent_config(cfg, name, 0)), knobs(full)
        changed = {k for k in a if a[k] != b[k]}
        assert changed == set(fields) and all(a[k] == v for k, v in fields.items()), name
    assert set(A.VARIANTS) == set(PAPER_TABLE_III["success_pct"])  # every row has the paper's numbers
    # the full model and the w/o-LSTM variant also get a second seed
    assert cfg.points()[-2:] == [("full", 1), ("no-lstm", 1)] and len(cfg.points()) == 9
    grid = A.AblationConfig(agent=A.AblationConfig().agent.with_env({"tau_k": 50}))
    other = A.agent_config(grid, "no-lstm", 3)
    assert other.seed == 3 and other.env.tau_k == 50 and A.eval_config(grid).env == EnvConfig(tau_k=50, scenes=A.eval_config(A.AblationConfig()).env.scenes)


def test_bad_grids_are_refused_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="unknown ablation variant.*no-memory"):
        A.AblationConfig(variants=("full", "no-memory"))
    with pytest.raises(ValueError, match="total_steps must be >= 1"):
        A.AblationConfig(agent=ppo.preset("cpu", total_steps=0))
    with pytest.raises(ValueError, match="--only five: not in this grid"):
        A.ablate(_cfg(), tmp_path / "g", only=["five"])
    with pytest.raises(ValueError, match="bank_sise"):  # a misspelt env setting, before any folder is made
        A.ablate(_cfg(env={"bank_sise": 60}), tmp_path / "g")
    with pytest.raises(FileNotFoundError):
        A.ablate(_cfg(weights=str(tmp_path / "none.pt")), tmp_path / "g")
    assert not (tmp_path / "g").exists()


def test_a_grid_refuses_another_configuration(tmp_path):
    out = tmp_path / "grid"
    run = A.open_grid(_cfg(), out)
    run.prepare()
    (out / "ablate.json").write_text(json.dumps(_cfg().to_json()))
    with pytest.raises(RunExistsError, match="--resume"):
        A.open_grid(_cfg(), out)
    A.open_grid(_cfg(), out, resume=True)  # the same grid continues
    with pytest.raises(RunConfigError, match=r"agent.total_steps: 64 stored, 128 now"):
        A.open_grid(_cfg(steps=128), out, resume=True)
    A.open_grid(_cfg(variants=("full",)), out, resume=True)  # running fewer variants is not a change


@pytest.mark.slow
def test_a_tiny_grid_trains_evaluates_resumes_and_writes_table3(scorer, tmp_path):
    cfg = _cfg(variants=("five-actions", "full"))
    out = tmp_path / "grid"
    t3 = A.ablate(cfg, out, only=["full"], scorer=scorer, bank_cache=tmp_path / "banks", progress=False)
    assert set(t3["variants"]) == {"full"} and not (out / "five-actions-s0").exists()
    final = out / "full-s0" / "final.pt"
    stamp = final.stat().st_mtime_ns
    with pytest.raises(RunExistsError):
        A.ablate(cfg, out, scorer=scorer, bank_cache=tmp_path / "banks", progress=False)
    t3 = A.ablate(cfg, out, resume=True, scorer=scorer, bank_cache=tmp_path / "banks", progress=False)
    assert final.stat().st_mtime_ns == stamp  # a finished point is not trained again
    assert set(t3["variants"]) == {"full", "five-actions"}
    full, five = t3["variants"]["full"], t3["variants"]["five-actions"]
    assert list(full["paper"]["apartments"]) == [81.7, 0.9] and list(five["paper"]["lofts"]) == [72.8, 1.0]
    fam = full["families"]["apartments"]
    assert fam["n"] == 2 and 0 <= fam["success_rate"] <= 1 and fam["mean_distance_m"] >= 0
    assert full["seeds"]["0"]["learning_curve"] and "steps" in full["seeds"]["0"]["learning_curve"][-1]
    # the same seeded starts for every variant; the five-action agent acts in a 5-action env
    r_full = json.loads((out / "eval" / "full-s0.json").read_text())
    r_five = json.loads((out / "eval" / "five-actions-s0.json").read_text())
    assert [e["start_pose"] for e in r_full["episodes"]["autophoto"]] == \
        [e["start_pose"] for e in r_five["episodes"]["autophoto"]]
    assert r_five["config"]["methods"]["autophoto"]["env_kwargs"] == {"n_actions": 5}
    # every move of every episode is counted (an episode's steps are its moves plus the final CAPTURE)
    assert sum(fam["moves"].values()) == sum(n - 1 for n in fam["episode_steps"]) and len(fam["episode_steps"]) == 2
    md = (out / "table3.md").read_text()
    assert "**our full method**" in md and "w/o 10, 90 deg rotation" in md and "81.7 ± 0.9" in md
    assert json.loads((out / "table3.json").read_text())["variants"].keys() == t3["variants"].keys()


def test_cli_checks_its_input_before_any_work(tmp_path, capsys):
    from autophoto.cli import main

    out = tmp_path / "g"
    assert main(["ablate", "--out", str(out), "--agent.env.bank-sise", "60"]) == 2  # a misspelt option
    assert "--agent.env.bank-sise" in capsys.readouterr().err and not out.exists()
    assert main(["ablate", "--out", str(out), "--agent.env.tau-rule", "nearest"]) == 2  # a bad value of a real key
    assert "tau_rule must be 'knn'" in capsys.readouterr().err and not out.exists()
    assert main(["ablate", "--out", str(out), "--agent.env.mode", "eval"]) == 2  # the protocol's own setting
    assert not out.exists()
    assert main(["ablate", "--out", str(out), "--weights", str(tmp_path / "none.pt")]) == 2
    assert not out.exists()
    assert main(["ablate", "--out", str(out), "--only", "no-memory"]) == 2
    assert "invalid choice 'no-memory'" in capsys.readouterr().err


_GRID_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
import torch
from autophoto.aesthetics.model import ModelPreset, Scorer, make_model
from autophoto.evaluation import ablate as A
from test_ablate import _cfg
torch.manual_seed(0)
scorer = Scorer(make_model(ModelPreset("tiny", 8, 32)))
A.ablate(_cfg(variants=("five-actions", "full")), {out!r}, resume={resume}, scorer=scorer,
         bank_cache={banks!r}, progress=False)
"""


@pytest.mark.slow
def test_a_grid_killed_between_points_continues_where_it_stopped(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    out, banks = tmp_path / "grid", tmp_path / "banks"
    tests = str(Path(__file__).parent)
    env = {**os.environ, "AUTOPHOTO_QUICK": "1"}
    code = _GRID_SCRIPT.format(tests=tests, out=str(out), resume=False, banks=str(banks))
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.PIPE, text=True)
    first = out / "eval" / "five-actions-s0.json"
    deadline = time.monotonic() + 900
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert first.exists(), proc.stderr.read() if proc.poll() is not None else "the first point never finished"
    proc.send_signal(signal.SIGKILL)  # mid-way through the second point
    proc.wait()
    assert not (out / "eval" / "full-s0.json").exists()
    stamp = (out / "five-actions-s0" / "final.pt").stat().st_mtime_ns
    code = _GRID_SCRIPT.format(tests=tests, out=str(out), resume=True, banks=str(banks))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (out / "five-actions-s0" / "final.pt").stat().st_mtime_ns == stamp  # not trained again
    t3 = json.loads((out / "table3.json").read_text())
    assert set(t3["variants"]) == {"five-actions", "full"}


def _fake_t3():
    def fam(p, n=100):
        return {"n": n, "success_rate": p, "success_se": (p * (1 - p) / n) ** 0.5, "median_steps": 5.0,
                "forced_capture_rate": 0.0, "mean_distance_m": 0.1}

    curve = [{"steps": 1000 * i, "success_rate": 0.1 * i, "ep_length": 10.0 - i} for i in range(5)]
    rows = {
        "no-lstm": {"label": A.VARIANTS["no-lstm"].label, "paper": PAPER_TABLE_III["success_pct"]["no-lstm"],
                    "families": {"apartments": fam(0.5), "lofts": fam(0.4)},
                    "seeds": {"0": {"learning_curve": curve}, "1": {"learning_curve": curve[:3]}},
                    "seed_spread": {"apartments": 0.05, "lofts": 0.02}},
        "full": {"label": A.VARIANTS["full"].label, "paper": PAPER_TABLE_III["success_pct"]["full"],
                 "families": {"apartments": fam(0.9)}, "seeds": {"0": {"learning_curve": curve}}},
    }
    return {"config": {"steps": 5000}, "variants": rows}


def test_table3_figures_draw_every_variant_the_paper_and_the_spread():
    import matplotlib

    matplotlib.use("Agg")
    from autophoto.viz import evaluation as V

    fig = V.table3_bars(_fake_t3())
    ax = fig.axes[0]
    bars = [p for p in ax.patches]
    assert len(bars) == 4  # 2 variants x 2 families, in VARIANTS order (no-lstm before full)
    heights = [b.get_height() for b in bars]
    assert heights[:2] == pytest.approx([50.0, 90.0]) and heights[2] == pytest.approx(40.0)
    assert heights[3] != heights[3]  # the full model has no loft row here: NaN, not 0
    assert [t.get_text() for t in ax.get_xticklabels()] == [A.VARIANTS["no-lstm"].label, A.VARIANTS["full"].label]
    diamonds = [ln for ln in ax.lines if ln.get_marker() == "D"]
    ys = sorted(y for ln in diamonds for y in ln.get_ydata())
    assert ys == sorted([62.7, 81.7, 55.4, 77.8])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "seed-to-seed spread (sd)" in labels and "paper (Gibson / Replica)" in labels
    fig = V.table3_learning_curves(_fake_t3(), window=3)
    no_lstm, full = fig.axes[:2]  # one panel a variant, in VARIANTS order
    assert [ax.get_title() for ax in fig.axes[:2]] == [A.VARIANTS["no-lstm"].label, A.VARIANTS["full"].label]
    # w/o LSTM: the full model's curve for reference, then its own smoothed mean over its two seeds,
    # on the steps both seeds cover (0-2000), with a band between them; the full model: one seed, no band
    ref, mean = no_lstm.get_lines()
    assert ref.get_label() == A.VARIANTS["full"].label and max(mean.get_xdata()) == 2000
    # at 2000 steps, seed 0 (five points) averages 0.1, 0.2, 0.3; seed 1 ends there, so averages 0.1, 0.2
    assert mean.get_ydata()[-1] == pytest.approx((0.2 + 0.15) / 2)
    assert len(no_lstm.collections) == 1 and len(full.collections) == 0 and len(full.get_lines()) == 1
    with pytest.raises(ValueError, match="no finished variant"):
        V.table3_bars({"variants": {}})
    with pytest.raises(ValueError, match="no learning curve"):
        V.table3_learning_curves(_fake_t3(), key="ep_reward")



def test_a_curve_is_smoothed_by_a_centred_moving_average_and_seeds_become_a_band():
    from autophoto.viz.evaluation import seed_band, smooth_curve

    assert smooth_curve([0, 1, 2, 3], [0, 3, 6, 9], window=3).tolist() == [1.5, 3.0, 6.0, 7.5]
    assert smooth_curve([3, 0, 2, 1], [9, 0, 6, 3], window=1).tolist() == [0, 3, 6, 9]  # ordered by steps
    with pytest.raises(ValueError):
        smooth_curve([0, 1], [0], window=3)
    a, b = [(0, 0.0), (10, 0.0), (20, 0.0)], [(0, 1.0), (10, 1.0)]
    mm = seed_band([a, b], window=1, points=3)
    assert mm["steps"].tolist() == [0, 5, 10] and mm["n_seeds"] == 2  # the steps both seeds cover
    assert mm["mean"].tolist() == [0.5] * 3 and mm["lo"].tolist() == [0] * 3 and mm["hi"].tolist() == [1] * 3
    sd = seed_band([a, b], window=1, points=3, band="std")
    assert sd["hi"] - sd["mean"] == pytest.approx([0.5**0.5] * 3)  # sample sd of {0, 1}
    one = seed_band([a], window=1)
    assert one["n_seeds"] == 1 and (one["lo"] == one["mean"]).all() and (one["hi"] == one["mean"]).all()
    with pytest.raises(ValueError, match="no common steps"):
        seed_band([[(0, 1.0), (5, 1.0)], [(10, 1.0), (20, 1.0)]])
    with pytest.raises(ValueError, match="band"):
        seed_band([a], band="iqr")


def test_the_quick_grid_is_tiny_and_notebook_table3_reads_the_shipped_table_or_a_grid(tmp_path, monkeypatch):
    q = A.quick_grid()
    assert q.variants == ("no-lstm", "full") and q.spread_seed is None and q.agent.total_steps == 256
    assert [v for v, _ in q.points()] == ["no-lstm", "full"] and q.agent.env.bank_size == 300
    acfg = A.agent_config(q, "no-lstm", 0)
    assert (acfg.n_envs, acfg.n_steps, acfg.total_steps, acfg.lstm) == (2, 64, 256, False)
    assert A.quick_grid(variants=("full",), steps=512).agent.total_steps == 512

    calls = []

    def fake_ablate(cfg, grid, resume=False, scorer=None, progress=True):
        calls.append((cfg, Path(grid), resume, progress))
        return {"variants": {}, "config": cfg.to_json()}

    monkeypatch.setattr(A, "ablate", fake_ablate)
    monkeypatch.chdir(tmp_path)
    nb = A.notebook_table3(quick=True)
    assert calls[-1] == (A.quick_grid(variants=("no-lstm", "full")), Path(A.QUICK_GRID_DIR), False, False)
    assert nb.source == f"the grid in {A.QUICK_GRID_DIR}" and nb.grid == Path(A.QUICK_GRID_DIR)
    # full mode, no finished grid where the variable points: the shipped table, nothing run, its path relative
    monkeypatch.setenv(A.GRID_ENV, str(tmp_path / "elsewhere"))
    n = len(calls)
    nb = A.notebook_table3(quick=False)
    shipped = A.load_shipped_table3()
    assert len(calls) == n and nb.t3 == shipped and nb.cfg == A.AblationConfig.from_json(shipped["config"])
    assert f"(autophoto/weights/{A.SHIPPED_TABLE3.name})" in nb.source and str(tmp_path) not in nb.source
    assert nb.grid == tmp_path / "elsewhere"
    # a finished grid there is read (ablate continues it: here, nothing left to run)
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "table3.json").write_text("{}")
    (tmp_path / "elsewhere" / "ablate.json").write_text("{}")
    nb = A.notebook_table3(quick=False)
    assert calls[-1][1:3] == (tmp_path / "elsewhere", True) and nb.source == "the grid in elsewhere"


def _episode(poses, steps, success=True, forced=False):
    """A run_recorded-shaped episode: the start, then a move to each pose, then CAPTURE."""
    from autophoto.constants import CAPTURE_ACTION

    recs = [{"pose": poses[0], "action": None}] + [{"pose": p, "action": 0} for p in poses[1:]]
    recs.append({"pose": poses[-1], "action": CAPTURE_ACTION})
    return {"steps": recs, "info": {"steps": steps, "success": success, "forced_capture": forced}}


def test_recorded_behaviour_counts_revisits_and_the_reading_follows_the_numbers():
    loop = _episode([(0, 0, 0), (0, 0, 30), (0, 0, 0), (0, 0, 30), (0, 0, 0)], 100, success=False, forced=True)
    short = _episode([(0, 0, 0), (0, 0, 30)], 2)
    walk = _episode([(0, 0, 0), (0, 0, 30), (0, 0, 60), (0, 0, 90)], 6)
    b = A.recorded_behaviour([loop, short])
    assert b == {"episodes": 2, "success": 0.5, "forced": 0.5, "median_steps": 51.0, "revisits": 1.5}
    with pytest.raises(ValueError):
        A.recorded_behaviour([])
    full = A.recorded_behaviour([walk, walk])
    assert full["revisits"] == 0 and full["median_steps"] == 6
    looping = A.memory_reading(A.recorded_behaviour([loop, loop]), full)
    assert "agent loops" in looping and "3.0 revisited poses an episode against 0.0" in looping
    assert "a median of 100 actions against 6" in looping and "(2 episodes each: a small sample)" in looping
    early = A.memory_reading(A.recorded_behaviour([short] * 20), A.recorded_behaviour([walk] * 20))
    assert "stops too early rather than loops" in early and "small sample" not in early
    assert "goes about as the full agent does" in A.memory_reading(full, full)
    assert "searches further" in A.memory_reading(A.recorded_behaviour([_episode([(0, 0, 0), (1, 0, 0)], 40)]), full)

def test_the_shipped_table3_loads_as_json_or_is_refused(tmp_path):
    assert A.load_shipped_table3(tmp_path / "none.json") is None
    good = tmp_path / "t3.json"
    good.write_text(json.dumps(_fake_t3()))
    assert set(A.load_shipped_table3(good)["variants"]) == {"no-lstm", "full"}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"rows": []}))
    with pytest.raises(ValueError, match="not a Table III"):
        A.load_shipped_table3(bad)


def test_a_grid_config_round_trips_through_json():
    agent = ppo.preset("cpu", total_steps=2048, n_envs=2,
                       env={"tau_k": 50, "scenes": (("apartments", 0), ("apartments", 1))})
    cfg = A.AblationConfig(agent=agent, variants=("no-lstm", "full"))
    back = A.AblationConfig.from_json(json.loads(json.dumps(cfg.to_json())))
    assert back == cfg
    assert A.agent_config(back, "no-lstm", 0) == A.agent_config(cfg, "no-lstm", 0)
    with pytest.raises(ValueError, match="not fields of an ablation grid's config: stepz"):
        A.AblationConfig.from_json({**cfg.to_json(), "stepz": 1})
    # the flat form of earlier versions (a grid's ablate.json, a Table III's config), migrated; one
    # that recorded the looks kept reads as the same grid
    flat = {"preset": "cpu", "steps": 2048, "seed": 0, "spread_seed": 1, "weights": None,
            "env_settings": [["world", 2], ["tau_k", 50]], "splits": ["apartments/test", "lofts/test"],
            "episodes_per_scene": 20, "eval_seed": 0, "variants": ["no-lstm", "full"],
            "agent_overrides": [["scenes", [["apartments", 0], ["apartments", 1]]], ["n_envs", 2]],
            "bank_size": 2000, "size": 128}
    assert A.AblationConfig.from_json(flat) == cfg
    assert A.AblationConfig.migrate(flat) == json.loads(json.dumps(cfg.to_json()))
    with pytest.raises(ValueError, match="one bank_size for both"):
        A.AblationConfig.from_json({**flat, "bank_size": 60})
    # the shipped Table III's grid is today's default one
    shipped = json.loads((A.WEIGHTS_DIR / "table3.json").read_text())["config"]
    assert A.AblationConfig.from_json(shipped) == A.AblationConfig(weights="autophoto/weights/aesthetic-cpu.pt")


@pytest.mark.slow
def test_two_workers_run_the_points_at_once_and_name_a_failed_point(tmp_path):
    cfg = _cfg(variants=("no-lstm", "five-actions", "full"))
    out, banks = tmp_path / "grid", tmp_path / "banks"
    # a point whose folder holds a checkpoint of unknown origin fails in its worker; the others go on
    bad = out / "no-lstm-s0"
    from autophoto._io import mark_folder

    mark_folder(out, "ablation grid")  # a grid, and a point of it, that autophoto made
    mark_folder(bad, "run")
    (bad / "checkpoints").mkdir(parents=True)
    (bad / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    (out / "ablate.json").write_text(json.dumps(cfg.to_json()))
    with pytest.raises(RuntimeError, match=r"ablation points failed: no-lstm-s0: .*rerun with --resume"):
        A.ablate(cfg, out, resume=True, bank_cache=banks, progress=False, workers=2, threads=1)
    assert (out / "eval" / "five-actions-s0.json").is_file() and (out / "eval" / "full-s0.json").is_file()
    r_full = json.loads((out / "eval" / "full-s0.json").read_text())
    r_five = json.loads((out / "eval" / "five-actions-s0.json").read_text())
    assert [e["start_pose"] for e in r_full["episodes"]["autophoto"]] == \
        [e["start_pose"] for e in r_five["episodes"]["autophoto"]]  # the same starts in either process
    import shutil

    shutil.rmtree(bad)
    t3 = A.ablate(cfg, out, resume=True, bank_cache=banks, progress=False, workers=2, threads=1)
    assert set(t3["variants"]) == {"no-lstm", "five-actions", "full"}


def test_moves_are_read_back_from_the_trajectory():
    import math

    from autophoto.evaluation.protocol import MOVE_KINDS, move_counts

    c, sn = math.cos(math.radians(-30)), math.sin(math.radians(-30))
    traj = [[0.0, 0.0, 0], [0.25, 0.0, 0], [0.25, 0.0, 330], [0.25, 0.0, 330],  # forward, right30, blocked
            [0.25 - 0.25 * c, -0.25 * sn, 330], [0.25 - 0.25 * c, -0.25 * sn, 60],  # backward, left90
            [0.25 - 0.25 * c, -0.25 * sn, 50], [0.25 - 0.25 * c, -0.25 * sn, 320]]  # right10, right90 (across 0)
    got = move_counts([{"trajectory": traj}, {"trajectory": [[1.0, 1.0, 0]]}, {}])
    assert set(got) == set(MOVE_KINDS) and "capture" not in got
    assert {k: v for k, v in got.items() if v} == {"forward": 1, "right30": 1, "blocked": 1, "backward": 1,
                                                   "left90": 1, "right10": 1, "right90": 1}
    with pytest.raises(ValueError, match="heading change of 20 degrees is no action's"):
        move_counts([{"trajectory": [[0, 0, 0], [0, 0, 20]], "scene": "lofts/2000", "episode": 3}])


def test_headings_seen_count_each_heading_of_an_episode_once():
    from autophoto.evaluation.protocol import summarize

    def rec(traj):
        return {"trajectory": traj, "success": True, "steps": len(traj), "start_score": 0.0, "final_score": 1.0}

    spin = rec([[0.0, 0.0, 0], [0.0, 0.0, 90], [0.0, 0.0, 180], [0.0, 0.0, 270], [0.0, 0.0, 360]])  # 360 is 0
    walk = rec([[0.0, 0.0, 0], [0.25, 0.0, 0], [0.25, 0.0, 350]])
    assert summarize([spin])["mean_headings"] == 4.0
    assert summarize([spin, walk])["mean_headings"] == 3.0  # (4 + 2) / 2
    assert summarize([spin, {**walk, "trajectory": []}])["mean_headings"] is None  # not recorded: unknown


def test_the_move_mix_figure_stacks_each_variants_moves():
    import matplotlib

    matplotlib.use("Agg")
    from autophoto.viz import evaluation as V

    t3 = _fake_t3()
    with pytest.raises(ValueError, match="no move counts"):
        V.move_mix_bars(t3)
    t3["variants"]["full"]["families"]["apartments"]["moves"] = {"forward": 1, "right30": 2, "right10": 1,
                                                                "blocked": 0, "backward": 0}
    t3["variants"]["no-lstm"]["families"]["apartments"]["moves"] = {"forward": 0, "left30": 3, "blocked": 1}
    t3["variants"]["no-lstm"]["families"]["lofts"]["moves"] = {"forward": 4}
    fig = V.move_mix_bars(t3)
    widths = [round(b.get_width()) for b in fig.axes[0].patches]  # per group, the variants in table order
    # no-lstm pooled: 4 forward of 8 moves, 3 left, 1 blocked; full: 1 forward, 3 right of 4
    assert widths == [50, 25, 0, 0, 0, 75, 38, 0, 12, 0]
    fig = V.move_mix_bars(t3, family="lofts")
    assert [round(b.get_width()) for b in fig.axes[0].patches][:2] == [100, 0]  # full has no loft moves: 0


@pytest.mark.slow
def test_shipped_agents_of_a_grid_are_used_for_exactly_their_point(tmp_path, monkeypatch):
    import importlib.util
    from pathlib import Path

    from autophoto.cards import read_card

    spec = importlib.util.spec_from_file_location("ship_ablations",
                                                  Path(__file__).resolve().parents[2] / "tools" / "ship_ablations.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    weights = tmp_path / "weights"
    monkeypatch.setattr(A, "SHIPPED_TABLE3", weights / "table3.gz")
    monkeypatch.setattr(A, "WEIGHTS_DIR", weights)
    cfg = _cfg(variants=("five-actions",))
    grid, banks = tmp_path / "grid", tmp_path / "banks"
    A.ablate(cfg, grid, bank_cache=banks, progress=False)
    assert tool.main(["table3", str(grid), "--command", "autophoto ablate --out grid", "--figure", ""]) == 0
    assert not A.shipped_agent_path("full").exists()  # not in this grid: not shipped
    path = A.shipped_agent_path("five-actions")
    card = read_card(path)
    assert card.metrics["table3"]["point"] == "five-actions-s0" and card.policy["n_actions"] == 5
    assert card.command == "autophoto ablate --out grid --only five-actions" and "5 actions" in card.what
    # an empty grid of the same configuration uses the shipped agent, set up for a 5-action env
    agent = A.point_agent(cfg, "five-actions", 0, tmp_path / "empty", train=False)
    assert agent.env_kwargs == {"n_actions": 5} and not (tmp_path / "empty").exists()
    # another configuration (or another seed) is not that point: it is trained, or refused with the fix
    with pytest.raises(FileNotFoundError, match="no shipped agent is this point.*--only five-actions"):
        A.point_agent(_cfg(variants=("five-actions",), steps=128), "five-actions", 0, tmp_path / "empty", train=False)
    with pytest.raises(FileNotFoundError, match="not trained"):
        A.point_agent(cfg, "five-actions", 1, tmp_path / "empty", train=False)
    with pytest.raises(SystemExit, match="--agents full: not finished"):
        tool.main(["table3", str(grid), "--command", "c", "--figure", "", "--agents", "full"])


def test_drops_against_the_full_model_carry_the_se_of_a_difference():
    t3 = _fake_t3()
    d = A.table3_drops(t3)
    assert list(d) == ["no-lstm"] and list(d["no-lstm"]) == ["apartments"]  # the full row has no lofts here
    c = d["no-lstm"]["apartments"]
    se = 100 * ((0.5 * 0.5 / 100) + (0.9 * 0.1 / 100)) ** 0.5
    assert c["ours"] == pytest.approx(-40.0) and c["se"] == pytest.approx(se) and c["z"] == pytest.approx(-40 / se)
    assert c["paper"] == pytest.approx(62.7 - 81.7)
    md = A.table3_drops_markdown(t3)
    assert f"| w/o LSTM | -40.0 ± {se:.1f} | -19.0 | - | - |" in md
    assert A.table3_drops({"variants": {"no-lstm": t3["variants"]["no-lstm"]}}) == {}


def test_table3_markdown_shows_headings_and_each_seed_of_the_spread_variants():
    t3 = _fake_t3()
    nl = t3["variants"]["no-lstm"]
    nl["families"]["apartments"]["mean_headings"] = 4.25
    nl["seeds"]["0"]["families"] = nl["families"]
    nl["seeds"]["1"]["families"] = {"apartments": {**nl["families"]["apartments"], "success_rate": 0.6,
                                                   "success_se": 0.049, "mean_headings": 7.0}}
    md = A.table3_markdown(t3)
    assert "| headings seen |" in md.splitlines()[0]
    assert "| 0.10 / 0.10 | 4.2 / - |" in md  # apartments recorded, lofts from before it was: '-'
    seeds = A.table3_seeds_markdown(t3).splitlines()
    assert len(seeds) == 4  # the header, its rule and no-lstm's two seeds; full has one seed: no row
    assert seeds[2] == "| w/o LSTM | 0 | 50.0 ± 5.0 | 40.0 ± 4.9 | 5 / 5 | 4.2 / - |"
    assert seeds[3] == "| w/o LSTM | 1 | 60.0 ± 4.9 | - | 5 | 7.0 |"


def test_headings_vs_success_plots_every_trained_agent_per_family():
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    from autophoto.viz import evaluation as V

    t3 = _fake_t3()
    with pytest.raises(ValueError, match="no headings seen"):
        V.headings_vs_success(t3)
    nl = t3["variants"]["no-lstm"]
    nl["seeds"]["0"]["families"] = {"apartments": {**nl["families"]["apartments"], "mean_headings": 4.0},
                                    "lofts": {**nl["families"]["lofts"], "mean_headings": 3.0}}
    nl["seeds"]["1"]["families"] = {"apartments": {**nl["families"]["apartments"], "success_rate": 0.7,
                                                   "mean_headings": 6.0}}
    t3["variants"]["full"]["families"]["apartments"]["mean_headings"] = 9.0
    fig = V.headings_vs_success(t3)
    ax = fig.axes[0]
    texts = sorted(t.get_text() for t in ax.texts)
    assert texts == sorted(["w/o LSTM (seed 0)", "w/o LSTM (seed 0)", "w/o LSTM (seed 1)", "our full method"])
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend[0].startswith("apartments") and "over 3 agents" in legend[0]
    r = np.corrcoef([4.0, 6.0, 9.0], [50.0, 70.0, 90.0])[0, 1]
    assert f"r = {r:.2f}" in legend[0]
    assert "over 1 agents" in legend[1]  # lofts: one agent, no correlation


@pytest.mark.slow
def test_a_grid_naming_a_shipped_model_from_the_repo_root_finds_it_from_any_folder(tmp_path, monkeypatch):
    # the shipped Table III records its model as autophoto/weights/aesthetic-cpu.pt, relative to the
    # repository's root; notebook 06 runs in notebooks/
    from autophoto.paths import SHIPPED_AESTHETIC, resolve_shipped

    monkeypatch.chdir(tmp_path)
    assert resolve_shipped("autophoto/weights/aesthetic-cpu.pt") == SHIPPED_AESTHETIC
    (tmp_path / "autophoto" / "weights").mkdir(parents=True)
    own = tmp_path / "autophoto" / "weights" / "aesthetic-cpu.pt"
    own.write_bytes(b"x")
    assert resolve_shipped("autophoto/weights/aesthetic-cpu.pt") == Path("autophoto/weights/aesthetic-cpu.pt")
    own.unlink()  # a file of that name here is the user's, and wins; without it the shipped one is used
    for other in ("runs/model.pt", "weights/aesthetic-cpu.pt", "/abs/autophoto/weights/x.pt"):
        assert resolve_shipped(other) == Path(other)
    cfg = A.AblationConfig(weights="autophoto/weights/aesthetic-cpu.pt")
    from autophoto.aesthetics.model import Scorer, load_weights

    assert cfg.scorer().hash == Scorer(load_weights(SHIPPED_AESTHETIC)).hash
    with pytest.raises(FileNotFoundError, match="no aesthetic checkpoint at runs/nothing.pt"):
        A.AblationConfig(weights="runs/nothing.pt").scorer()


def test_build_banks_builds_each_scene_the_grid_trains_or_evaluates_on_once(monkeypatch, tmp_path):
    import autophoto.env.threshold as T

    calls = []
    monkeypatch.setattr(T, "build_bank", lambda scene, fn, h, n, size, cache_dir, progress: calls.append(
        (scene.family, scene.seed, h, n, size, Path(cache_dir), progress)))

    class FakeScorer:
        hash = "abc"

        def score(self, imgs):
            raise AssertionError("not called: build_bank is replaced")

    keys = A.build_banks(A.quick_grid(), scorer=FakeScorer(), bank_cache=tmp_path)
    assert keys == [("apartments", 0), ("apartments", 1), ("apartments", 1003), ("lofts", 2003)]
    assert [c[:2] for c in calls] == keys
    assert all(c[2:] == ("abc", 300, 128, tmp_path, False) for c in calls)
