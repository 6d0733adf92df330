"""The run layer (autophoto.runs): one resume-or-refuse, one config check, config.json + versions and
atomic state, used by aesthetic training, PPO, behaviour cloning and the evaluation checkpoints."""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import pytest
from conftest import stale_temp_dir, stale_temp_name

import autophoto  # noqa: F401
from autophoto import runs
from autophoto._io import MARK_FILE, mark_folder
from autophoto.errors import CheckpointError, RunConfigError, RunExistsError

ROOT = Path(__file__).resolve().parents[1]


# --- RunDir ---------------------------------------------------------------------------------------
def test_a_folder_that_holds_a_run_is_refused_with_one_message(tmp_path):
    mark_folder(tmp_path / "run", "run")
    (tmp_path / "run" / "ck.pt").write_bytes(b"old")
    with pytest.raises(RunExistsError) as e:
        runs.RunDir(tmp_path / "run", {"a": 1}, marks=("ck.pt",))
    msg = str(e.value)
    assert str(tmp_path / "run") in msg and "ck.pt" in msg
    assert "--resume" in msg and "--overwrite" in msg and "--out" in msg
    assert isinstance(e.value, CheckpointError) and isinstance(e.value, RuntimeError)
    # resume needs what it resumes from
    with pytest.raises(RunExistsError, match="no state.json to resume from"):
        runs.RunDir(tmp_path / "run", marks=("ck.pt", "state.json"), resumable=("state.json",), resume=True)
    with pytest.raises(ValueError, match="not both"):
        runs.RunDir(tmp_path / "run", resume=True, overwrite=True)
    # nothing there: a fresh run, even with resume; a run there and resume: continued
    fresh = runs.RunDir(tmp_path / "new", marks=("ck.pt",), resume=True)
    assert not fresh.resuming and not fresh.found and not (tmp_path / "new").exists()  # opening writes nothing
    assert runs.RunDir(tmp_path / "run", marks=("ck.pt",), resume=True).resuming


def test_overwrite_deletes_the_old_run_and_prepare_reclaims_leftovers(tmp_path):
    out = tmp_path / "run"
    mark_folder(out, "run")
    (out / "checkpoints").mkdir(parents=True)
    for name in ("checkpoints/latest.pt", "progress.csv", "progress.part1.csv", "progress.part2.csv", "notes.txt"):
        (out / name).write_text("old")
    (out / stale_temp_name("tmp", "state.json")).write_text("half")  # a killed run's
    stale_temp_dir(out, "staging", "x", reused=True)  # its pid now another process's
    theirs = [".state.json.abcd1234.tmp", ".notes.old-20240101", ".x.building-99999"]  # not autophoto's names
    for name in theirs:
        (out / name).write_text("the user's")
    run = runs.RunDir(out, {}, overwrite=True, marks=("checkpoints/latest.pt",),
                      owned=("checkpoints", "progress.csv", "progress.part*.csv"))
    assert run.overwrite and (out / "checkpoints" / "latest.pt").exists()  # nothing deleted before prepare
    run.prepare()
    assert sorted(p.name for p in out.iterdir()) == sorted([MARK_FILE, "notes.txt", *theirs])  # only the run's goes


def test_a_folder_of_the_users_is_not_a_run(tmp_path):
    """A non-empty folder autophoto did not mark is refused, naming what is there, even with
    --overwrite or --resume; nothing in it changes. An empty or new one is marked on prepare."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "config.json").write_text('{"my": "settings"}')
    (mine / "notes.txt").write_text("x")
    for kw in ({}, {"overwrite": True}, {"resume": True}):
        with pytest.raises(RunExistsError, match=r"holds files autophoto did not make \(config.json, notes.txt\)"):
            runs.RunDir(mine, {"a": 1}, **kw)
    assert sorted(p.name for p in mine.iterdir()) == ["config.json", "notes.txt"]
    assert (mine / "config.json").read_text() == '{"my": "settings"}'
    (tmp_path / "afile").write_text("x")
    with pytest.raises(RunExistsError, match="is a file, not a folder"):
        runs.RunDir(tmp_path / "afile")
    (tmp_path / "empty").mkdir()
    runs.RunDir(tmp_path / "empty").prepare()
    assert runs.owns_folder(tmp_path / "empty") and (tmp_path / "empty" / MARK_FILE).is_file()
    # a folder the user filled between opening and preparing the run is refused too
    late = runs.RunDir(tmp_path / "late")
    (tmp_path / "late").mkdir()
    (tmp_path / "late" / "thesis.tex").write_text("x")
    with pytest.raises(RunExistsError, match="thesis.tex"):
        late.prepare()
    # a run of an earlier autophoto (no mark, but its versions.json) is still one
    old = tmp_path / "old"
    old.mkdir()
    (old / "config.json").write_text("{}")
    (old / "versions.json").write_text(json.dumps({"sessions": [{"resumed": False, "versions": {"autophoto": "0.1"}}]}))
    assert runs.RunDir(old, {}, resume=True, marks=("config.json",)).resuming


def test_resume_of_nothing_is_refused_where_the_caller_says_so(tmp_path):
    with pytest.raises(RunExistsError, match="no such folder"):
        runs.RunDir(tmp_path / "nosuch", resume=True, marks=("ablate.json",), what="ablation grid", must_resume=True)
    assert not (tmp_path / "nosuch").exists()
    mark_folder(tmp_path / "g", "grid")
    with pytest.raises(RunExistsError, match="no ablate.json there"):
        runs.RunDir(tmp_path / "g", resume=True, marks=("ablate.json",), must_resume=True)


def test_check_config_lists_each_differing_key_stored_vs_now(tmp_path):
    with pytest.raises(RunConfigError) as e:
        runs.check_config({"lr": 0.001, "seed": 1, "steps": 10, "same": (1, 2)},
                          {"lr": 0.002, "seed": 1, "steps": 20, "same": [1, 2]}, ignore=("steps",),
                          where="the run in X", made_with="another config", hint="use another --out")
    msg = str(e.value)
    assert msg == "the run in X was made with another config (lr: 0.001 stored, 0.002 now); use another --out"
    assert isinstance(e.value, ValueError) and isinstance(e.value, CheckpointError)
    assert runs.config_diff({"a": 1, "b": 2}, {"a": 1, "b": 3, "c": 4}) == [("b", 2, 3), ("c", None, 4)]
    assert runs.config_diff({"a": 1, "b": 2}, {"a": 1, "b": 3}, keys=["a"]) == []
    # RunDir checks its stored config.json only when it continues a run
    run = runs.RunDir(tmp_path, {"lr": 0.1})
    run.write_config()
    again = runs.RunDir(tmp_path, {"lr": 0.2}, resume=True)
    with pytest.raises(RunConfigError, match=r"lr: 0\.1 stored, 0\.2 now"):
        again.check_config()
    runs.RunDir(tmp_path, {"lr": 0.2}, overwrite=True).check_config()  # overwriting: not compared
    (tmp_path / "config.json").write_text("{broken")
    with pytest.raises(RunConfigError, match="corrupt"):
        runs.RunDir(tmp_path, {"lr": 0.2}, resume=True).check_config()


def test_config_versions_and_state_are_written_atomically(tmp_path):
    run = runs.RunDir(tmp_path / "r", {"preset": "cpu", "scenes": (("apartments", 1),)}).prepare()
    run.write_config()
    assert json.loads((tmp_path / "r" / "config.json").read_text()) == {"preset": "cpu",
                                                                       "scenes": [["apartments", 1]]}
    sessions = json.loads((tmp_path / "r" / "versions.json").read_text())["sessions"]
    assert len(sessions) == 1 and not sessions[0]["resumed"]
    assert {"python", "torch", "numpy", "autophoto"} <= set(sessions[0]["versions"])
    resumed = runs.RunDir(tmp_path / "r", {"preset": "cpu"}, resume=True)
    resumed.write_config()  # a resumed session is added, not written over the first
    sessions = json.loads((tmp_path / "r" / "versions.json").read_text())["sessions"]
    assert [s["resumed"] for s in sessions] == [False, True]
    run.write_state({"step": 3}, "checkpoints/state.json")
    assert run.read_state("checkpoints/state.json") == {"step": 3}
    assert [p.name for p in (tmp_path / "r").rglob(".*")] == [MARK_FILE]  # no temporary file left behind


# --- the four jobs use it ---------------------------------------------------------------------------
USERS = ("autophoto/aesthetics/train.py", "autophoto/agents/ppo.py", "autophoto/agents/imitation.py",
         "autophoto/evaluation/protocol.py")


def _imports_runs(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module in ("runs", "autophoto.runs"):
            names |= {a.name for a in node.names}
    return names


def test_the_trainers_and_the_evaluation_use_the_run_layer():
    for rel in USERS:
        assert _imports_runs(ROOT / rel) & {"RunDir", "check_config"}, rel
    # the layer's jobs are written nowhere else: no refusal of an existing run, no private config diff
    for path in sorted((ROOT / "autophoto").rglob("*.py")):
        if path.name == "runs.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        raised = [c.value for r in ast.walk(tree) if isinstance(r, ast.Raise)
                  for c in ast.walk(r) if isinstance(c, ast.Constant) and isinstance(c.value, str)]
        assert not [t for t in raised if "already holds a" in t], path
        defs = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
        assert not defs & {"_config_diff", "_write_json_atomic"}, path


def test_runs_is_a_leaf():
    tree = ast.parse((ROOT / "autophoto" / "runs.py").read_text(encoding="utf-8"))
    mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level}
    assert mods <= {"_io", "errors", "versions", "paths"}


# --- through the trainers ---------------------------------------------------------------------------
@pytest.mark.slow
def test_ppo_writes_its_config_and_versions_and_overwrite_starts_over(scorer, tmp_path):
    from autophoto.agents import ppo
    from autophoto.env.config import EnvConfig

    cfg = ppo.AgentConfig(preset="test", total_steps=32, n_envs=2, n_steps=16, n_minibatches=2, n_epochs=1,
                          env=EnvConfig(scenes=(("apartments", 1000),), bank_size=60, size=32, max_actions=12),
                          milestones=(), checkpoint_minutes=60.0)
    out = tmp_path / "run"
    ppo.train(cfg, out, scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    assert ppo.AgentConfig.from_json(json.loads((out / "config.json").read_text())) == cfg
    assert len(json.loads((out / "versions.json").read_text())["sessions"]) == 1
    with pytest.raises(RunExistsError, match="--overwrite"):
        ppo.train(cfg, out, scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    with pytest.raises(RunConfigError, match=r"another config \(n_epochs: 1 stored, 2 now\)"):
        ppo.train(dataclasses.replace(cfg, n_epochs=2), out, resume=True, scorer=scorer, bank_cache=tmp_path,
                  device="cpu", progress=False)
    (out / "progress.part1.csv").write_text("an older part")
    model, state = ppo.train(dataclasses.replace(cfg, n_epochs=2), out, overwrite=True, scorer=scorer, bank_cache=tmp_path,
                             device="cpu", progress=False)
    assert model.num_timesteps == 32 and state["config"]["n_epochs"] == 2
    assert not (out / "progress.part1.csv").exists()  # the old run's learning curve went with it
    assert len(json.loads((out / "versions.json").read_text())["sessions"]) == 1


def test_behaviour_cloning_refuses_names_overwrite_and_replaces(tmp_path):
    import numpy as np

    from autophoto.agents import imitation as IM

    rng = np.random.default_rng(0)
    eps = [dict(obs=rng.normal(size=(3, 6)), actions=[0, 1, 3], scores=[0.0] * 3, family="apartments", seed=1,
                scene_index=0, start_pose=(1.0, 1.0, 0.0), final_pose=(1.0, 1.0, 0.0), start_score=0.0,
                final_score=1.0, tau=0.5) for _ in range(6)]
    d = IM.Demos.from_episodes(eps, 6, [6])
    kw = dict(batch_size=4, progress=False, out=tmp_path)
    IM.train_bc(d, epochs=1, **kw)
    with pytest.raises(RunExistsError, match="--resume.*--overwrite"):
        IM.train_bc(d, epochs=1, **kw)
    with pytest.raises(RunConfigError, match=r"other data or settings \(lr: 0\.0001 stored, 0\.001 now\)"):
        IM.train_bc(d, epochs=2, lr=1e-3, resume=True, **kw)
    _, log = IM.train_bc(d, epochs=1, lr=1e-3, overwrite=True, **kw)
    assert [r["epoch"] for r in log] == [1]


def test_evaluation_checkpoint_mismatch_names_the_keys(scorer, tmp_path):
    from autophoto.agents.baselines import make_baseline
    from autophoto.evaluation import protocol as P

    ck = tmp_path / "ck.json"
    P.save_results({"format": P.CHECKPOINT_FORMAT, "config": {"protocol": P.PROTOCOL, "budget_limit": 16},
                    "completed": [], "episodes": {}}, ck)
    with pytest.raises(RunConfigError) as e:  # refused before any environment is built
        P.evaluate({"random": make_baseline("random")},
                   P.eval_config([("apartments", 1000)], episodes_per_scene=1, budget_limit=8), scorer=scorer,
                   bank_cache=tmp_path / "banks", checkpoint=ck, progress=False)
    assert "budget_limit: 16 stored, 8 now" in str(e.value) and f"delete {ck}" in str(e.value)
    assert not (tmp_path / "banks").exists()


def test_imitation_recipe_refuses_another_config_before_any_demonstration(tmp_path, monkeypatch):
    from autophoto.agents import imitation as IM

    monkeypatch.setattr(IM, "generate_demos", lambda *a, **k: pytest.fail("demonstrations before the refusal"))
    mark_folder(tmp_path, "imitation run")  # a run autophoto made
    (tmp_path / "config.json").write_text(json.dumps({**IM.IMITATION_PRESETS["cpu"].to_json(), "lr": 0.5}))
    with pytest.raises(RunConfigError, match=r"another imitation config \(lr: 0\.5 stored, 0\.0001 now\)"):
        IM.imitation_recipe(tmp_path, preset="cpu", progress=False)
    # more epochs continue the same run
    (tmp_path / "config.json").write_text(json.dumps({**IM.IMITATION_PRESETS["cpu"].to_json(), "epochs": 5}))
    with pytest.raises(pytest.fail.Exception, match="demonstrations before the refusal"):
        IM.imitation_recipe(tmp_path, preset="cpu", progress=False)
    assert json.loads((tmp_path / "config.json").read_text())["epochs"] == 50
