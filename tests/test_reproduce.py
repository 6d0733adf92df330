"""`make reproduce` / `autophoto reproduce` (autophoto.reproduce): the plan of an empty root, done
stages skipped, partial ones resumed with their command's flag, a changed configuration refused
naming the field, a failing stage stopping the chain by name, and every real stage's command
parsed by autophoto's own parser (a renamed option fails here), its configuration the code's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from autophoto import reproduce as R
from autophoto._io import MARK_FILE, mark_folder
from autophoto.errors import RunExistsError

ROOT = Path(__file__).resolve().parents[1]
BUILT = [s for s in R.STAGES if s.built]


# ------------------------------------------------------------------------------ a tiny fake chain
def fake_chain():
    a = R.Stage("a", ("make-a", "--out", "{root}/a"), ("a/out.txt",), what="A", partial=("a/part.txt",),
                config_files=("a/config.json",), config={"n": 3, "mode": "x"}, resume_args=("--resume",),
                duration_s=60, source="test: a")
    b = R.Stage("b", ("make-b", "--in", "{root}/a/out.txt", "--out", "{root}/b"), ("b/out.txt",), what="B",
                partial=("b/.building-*",), depends=("a",), resumable=False, duration_s=120, source="test: b")
    return (a, b)


class Executor:
    """Stands in for the autophoto commands: records each argv; ``make-a`` writes a's output and
    config, ``make-b`` b's; ``fail`` names commands that exit with that status instead."""

    def __init__(self, root: Path, fail: dict | None = None, write: bool = True):
        self.root, self.fail, self.write, self.calls = root, fail or {}, write, []

    def __call__(self, argv):
        self.calls.append(list(argv))
        if argv[0] in self.fail:
            return self.fail[argv[0]]
        if self.write and argv[0] == "make-a":
            _write(self.root / "a/config.json", json.dumps({"n": 3, "mode": "x", "other": 1}))
            _write(self.root / "a/out.txt", "a")
        if self.write and argv[0] == "make-b":
            assert (self.root / "a/out.txt").exists()  # b consumes a's output from the same root
            _write(self.root / "b/out.txt", "b")
        return 0


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def _states(root, stages):
    return [r["state"] for r in R.plan(root, stages=stages)]


# ------------------------------------------------------------------------------ the plan
def test_the_plan_of_an_empty_root_lists_every_stage_missing_with_a_duration_and_the_total(tmp_path):
    root = tmp_path / "nothing-yet"
    rows = R.plan(root)
    assert [r["stage"] for r in rows] == [s.name for s in R.STAGES]
    for r in rows:
        assert r["state"] == "missing", r
        assert r["duration_s"] > 0 and len(r["source"]) > 10, r  # a number and where it comes from
    text = R.format_plan(rows, root)
    total = sum(s.duration_s for s in BUILT)
    assert R.total_s(rows) == pytest.approx(total) and 12 * 3600 < total < 16 * 3600
    assert f"total: {R.format_duration(total)} on our 2-core CPU" in text
    assert f"0 of {len(rows)} stages done, {R.format_duration(total)} left to run" in text
    for s in R.STAGES:
        assert f" {s.name} " in text and f"$ {R.shown(s.command(root))}" in text
    assert not root.exists()  # planning writes nothing


def test_the_plan_imports_nothing_heavy():
    code = ("import sys; from autophoto import reproduce as R; R.format_plan(R.plan('runs/x-none')); "
            "print(sorted(m for m in ('torch', 'mujoco', 'stable_baselines3', 'sb3_contrib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_format_duration():
    assert [R.format_duration(s) for s in (30, 150, 3240, 4190, 32752, None)] == [
        "30 s", "2.5 min", "54 min", "70 min", "9 h 6 min", "?"]


# ------------------------------------------------------------------------------ run: skip, resume, run
def test_a_done_stage_with_a_matching_config_is_skipped(tmp_path):
    mark_folder(tmp_path, "reproduce root")  # a root of an earlier reproduce
    stages = fake_chain()
    _write(tmp_path / "a/out.txt", "a")
    _write(tmp_path / "a/config.json", json.dumps({"n": 3, "mode": "x", "threads": None}))  # other fields: free
    _write(tmp_path / "b/out.txt", "b")
    assert _states(tmp_path, stages) == ["done", "done"]
    ex, said = Executor(tmp_path), []
    assert R.run(tmp_path, stages=stages, execute=ex, echo=said.append) == 0
    assert ex.calls == []
    assert said[:2] == ["[1/2] a: done, skipped", "[2/2] b: done, skipped"]


def test_missing_stages_run_in_order_each_reading_the_earlier_outputs(tmp_path):
    stages = fake_chain()
    assert _states(tmp_path, stages) == ["missing", "missing"]
    ex = Executor(tmp_path)
    assert R.run(tmp_path, stages=stages, execute=ex, echo=lambda s: None) == 0
    assert ex.calls == [["make-a", "--out", f"{tmp_path}/a"], ["make-b", "--in", f"{tmp_path}/a/out.txt", "--out",
                                                                 f"{tmp_path}/b"]]
    assert _states(tmp_path, stages) == ["done", "done"]
    log = [json.loads(line) for line in (tmp_path / R.LOG_FILE).read_text().splitlines()]
    assert [(e["stage"], e["exit"], e["state_before"]) for e in log] == [("a", 0, "missing"), ("b", 0, "missing")]
    ex2 = Executor(tmp_path)
    R.run(tmp_path, stages=stages, execute=ex2, echo=lambda s: None)
    assert ex2.calls == []  # run again: everything is done


def test_a_partial_stage_resumes_with_its_commands_flag_and_one_that_cannot_restarts(tmp_path):
    mark_folder(tmp_path, "reproduce root")  # a root of an earlier reproduce
    stages = fake_chain()
    _write(tmp_path / "a/part.txt", "half")
    _write(tmp_path / "a/config.json", json.dumps({"n": 3, "mode": "x"}))
    _write(tmp_path / "b/.building-123", "")
    assert _states(tmp_path, stages) == ["partial (resumes)", "partial (restarts)"]
    assert R.plan(tmp_path, stages=stages)[0]["command"][-1] == "--resume"
    ex = Executor(tmp_path)
    R.run(tmp_path, stages=stages, execute=ex, echo=lambda s: None)
    assert ex.calls[0] == ["make-a", "--out", f"{tmp_path}/a", "--resume"]
    assert ex.calls[1][-1] != "--resume"  # b has no resume flag: its command starts that part again


def test_a_root_of_the_users_is_refused_before_any_stage(tmp_path):
    stages = fake_chain()
    _write(tmp_path / "thesis/chapter1.tex", "mine")
    ex = Executor(tmp_path)
    with pytest.raises(RunExistsError, match=r"--root .* holds files autophoto did not make \(thesis\)"):
        R.run(tmp_path, stages=stages, execute=ex, echo=lambda s: None)
    assert ex.calls == [] and sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]
    # a new root is marked as autophoto's when the chain starts
    R.run(tmp_path / "new", stages=stages, execute=Executor(tmp_path / "new"), echo=lambda s: None)
    assert (tmp_path / "new" / MARK_FILE).is_file()


def test_a_changed_config_is_stale_naming_the_field_and_run_refuses_it_before_any_work(tmp_path):
    mark_folder(tmp_path, "reproduce root")  # a root of an earlier reproduce
    stages = fake_chain()
    b = R.Stage("b", ("make-b",), ("b/out.txt",), config_files=("b/meta.json",), config_key="config",
                config={"episodes": 100, "seed": 0}, depends=("a",), duration_s=1, source="test")
    stages = (stages[0], b)
    _write(tmp_path / "b/out.txt", "old results")
    _write(tmp_path / "b/meta.json", json.dumps({"config": {"episodes": 20, "seed": 0}}))
    state = _states(tmp_path, stages)
    assert state[0] == "missing"
    assert state[1] == "stale: b/meta.json: episodes 20 stored, 100 expected"
    ex = Executor(tmp_path)
    with pytest.raises(R.StageError) as e:
        R.run(tmp_path, stages=stages, execute=ex, echo=lambda s: None)
    msg = str(e.value)
    assert "stage b is stale: b/meta.json: episodes 20 stored, 100 expected" in msg
    assert f"delete {tmp_path}/b" in msg and "another --root" in msg
    assert ex.calls == []  # not even the missing stage a before it: the refusal comes first
    assert (tmp_path / "b/out.txt").read_text() == "old results"  # never overwritten
    _write(tmp_path / "b/meta.json", json.dumps({"config": {"seed": 0}}))
    assert _states(tmp_path, stages)[1] == "stale: b/meta.json: episodes absent stored, 100 expected"
    _write(tmp_path / "b/meta.json", "{not json")
    assert _states(tmp_path, stages)[1].startswith("stale: b/meta.json is not readable JSON")


def test_a_stage_older_than_a_dependency_remade_since_is_stale(tmp_path):
    stages = fake_chain()
    ex = Executor(tmp_path)
    R.run(tmp_path, stages=stages, execute=ex, echo=lambda s: None)
    later = time.time() + 60
    os.utime(tmp_path / "a/out.txt", (later, later))  # a remade after b was made from it
    assert _states(tmp_path, stages) == ["done", "stale: older than the outputs of a (remade since)"]
    with pytest.raises(R.StageError, match="stage b is stale"):
        R.run(tmp_path, stages=stages, execute=Executor(tmp_path), echo=lambda s: None)


def test_a_failing_stage_stops_the_chain_naming_the_stage_and_the_command_to_rerun(tmp_path):
    stages = fake_chain()
    ex = Executor(tmp_path, fail={"make-a": 1})
    with pytest.raises(R.StageError) as e:
        R.run(tmp_path, stages=stages, execute=ex, echo=lambda s: None)
    msg = str(e.value)
    assert msg.startswith("stage a failed (exit status 1)")
    assert f"autophoto make-a --out {tmp_path}/a" in msg
    assert f"autophoto reproduce --root {tmp_path} --only a" in msg
    assert ex.calls == [["make-a", "--out", f"{tmp_path}/a"]]  # b never ran
    (entry,) = [json.loads(line) for line in (tmp_path / R.LOG_FILE).read_text().splitlines()]
    assert entry["stage"] == "a" and entry["exit"] == 1


def test_a_command_that_succeeds_without_making_its_outputs_stops_the_chain(tmp_path):
    ex = Executor(tmp_path, write=False)
    with pytest.raises(R.StageError, match=r"stage a: its command finished but the stage is missing \(missing: "
                                           r"a/out.txt\)"):
        R.run(tmp_path, stages=fake_chain(), execute=ex, echo=lambda s: None)
    assert len(ex.calls) == 1


def test_an_interrupted_stage_ends_the_chain_as_an_interrupt(tmp_path):
    ex = Executor(tmp_path, fail={"make-a": 130})
    said = []
    with pytest.raises(KeyboardInterrupt):
        R.run(tmp_path, stages=fake_chain(), execute=ex, echo=said.append)
    assert "interrupted" in said[-1] and "resumes it" in said[-1] and len(ex.calls) == 1


def test_the_real_executor_runs_autophoto_and_its_failure_stops_the_chain(tmp_path, capfd):
    bad = R.Stage("bad", ("no-such-command", "--out", "{root}/x"), ("x/out.txt",), duration_s=1, source="test")
    after = R.Stage("after", ("never",), ("y",), depends=("bad",), duration_s=1, source="test")
    with pytest.raises(R.StageError, match=r"stage bad failed \(exit status 2\)"):
        R.run(tmp_path, stages=(bad, after), echo=lambda s: None)
    assert "unknown command 'no-such-command'" in capfd.readouterr().err  # autophoto's own parser said so


def test_only_runs_the_named_stages_whose_other_dependencies_must_be_done(tmp_path):
    stages = fake_chain()
    ex = Executor(tmp_path)
    with pytest.raises(R.StageError, match=f"stage b needs a, which is not done .missing.; run it first: "
                                           f"autophoto reproduce --root {tmp_path} --only a"):
        R.run(tmp_path, only=["b"], stages=stages, execute=ex, echo=lambda s: None)
    assert ex.calls == []
    R.run(tmp_path, only=["a"], stages=stages, execute=ex, echo=lambda s: None)
    R.run(tmp_path, only=["b"], stages=stages, execute=ex, echo=lambda s: None)
    assert [c[0] for c in ex.calls] == ["make-a", "make-b"]
    with pytest.raises(ValueError, match="unknown stage.s. c; the stages are a, b"):
        R.plan(tmp_path, only=["c"], stages=stages)


def test_a_stage_not_built_yet_says_so_and_is_skipped(tmp_path):
    a, _ = fake_chain()
    later = R.Stage("later", ("not-yet", "--out", "{root}/l"), ("l/out.txt",), depends=("a",), built=False,
                    source="not built yet: there is no such command")
    stages = (a, later)
    assert _states(tmp_path, stages) == ["missing", "not built yet"]
    ex, said = Executor(tmp_path), []
    assert R.run(tmp_path, stages=stages, execute=ex, echo=said.append) == 0
    assert [c[0] for c in ex.calls] == ["make-a"]
    assert said[-2] == "[2/2] later: not built yet, skipped (not built yet: there is no such command)"
    assert said[-1].endswith("not built yet: later")
    with pytest.raises(R.StageError, match="stage later is not built yet"):
        R.run(tmp_path, only=["later"], stages=stages, execute=ex, echo=said.append)
    text = R.format_plan(R.plan(tmp_path, stages=stages), tmp_path)
    assert "without later: no duration" in text


# ------------------------------------------------------------------------------ the real stages
def test_every_real_stage_command_parses_with_autophotos_parser_and_stays_in_its_root():
    from autophoto.aesthetics import datagen
    from autophoto.cli import parse_command

    root = "runs/reproduce-test"
    for s in BUILT:
        for argv in (s.command(root), s.command(root) + list(s.resume_args)):
            if argv[:2] == list(R.DATAGEN):  # the pretraining sets: the data generator's own entry
                args = datagen.build_parser().parse_args(argv[2:])
                assert args.world == 1, s.name  # the frozen first looks, nowhere else
            else:
                args = parse_command(argv)  # a renamed or removed option fails here
                assert callable(args.run), s.name
            for dest in ("out", "json", "cache", "bank_cache", "checkpoint", "figures", "data", "weights", "ven",
                         "agent", "imitation", "results"):
                value = getattr(args, dest, None)
                if isinstance(value, str):  # every output, and every model it reads, is the root's
                    assert str(value).startswith(root + "/"), (s.name, dest, value)
        assert set(s.depends) <= {t.name for t in R.STAGES[:R.STAGES.index(s)]}, s.name  # chain order
    assert BUILT == list(R.STAGES)  # every stage's command exists


def test_a_real_stage_with_another_config_is_stale_naming_the_field(tmp_path):
    _write(tmp_path / "agent/final.pt", "")
    from autophoto.agents import ppo

    card = ppo.preset("cpu").to_json()  # what the first part of the agent records
    _write(tmp_path / "agent/config.json", json.dumps({**card, "total_steps": 1000}))
    state = R.stage_state(next(s for s in R.STAGES if s.name == "agent"), tmp_path)
    assert state == "stale: agent/config.json: total_steps 1000 stored, 400000 expected"
    _write(tmp_path / "agent/config.json", json.dumps(card))
    assert R.stage_state(next(s for s in R.STAGES if s.name == "agent"), tmp_path) == "done"
    table3 = next(s for s in R.STAGES if s.name == "table3")
    grid = table3.expected_config(tmp_path)
    # the root's model, not the shipped one
    assert grid["weights"] == f"{tmp_path}/aesthetics/ours/aesthetic-cpu.pt" and grid["agent"] == card_of_grid(grid)
    _write(tmp_path / "ablate/ablate.json", json.dumps({**grid, "weights": None}))
    assert R.stage_state(table3, tmp_path) == (f"stale: ablate/ablate.json: weights null stored, "
                                               f"\"{tmp_path}/aesthetics/ours/aesthetic-cpu.pt\" expected")


def card_of_grid(grid):
    """The agent of Table III's grid: the cpu preset at the grid's budget, the paper's env."""
    from autophoto.agents import ppo
    from autophoto.evaluation.ablate import ABLATION_STEPS

    return json.loads(json.dumps(ppo.preset("cpu", total_steps=ABLATION_STEPS).to_json()))


def _materialise(stage, root: Path) -> None:
    """What a stage's command leaves: its outputs and its recorded configuration."""
    for p in stage.outputs:
        _write(root / p.replace("*", "x"), "made")
    cfg = stage.expected_config(root)
    for name in stage.config_files[:1]:
        _write(root / name, json.dumps({stage.config_key: cfg} if stage.config_key else cfg))


def test_the_real_chain_runs_every_stage_once_in_order_then_skips_them(tmp_path):
    by_command = {tuple(s.command(tmp_path)): s for s in R.STAGES}
    order = []

    def fake(argv):
        stage = by_command[tuple(argv)]
        order.append(stage.name)
        _materialise(stage, tmp_path)
        return 0

    said = []
    assert R.run(tmp_path, execute=fake, echo=said.append) == 0
    assert order == [s.name for s in BUILT]
    assert said[-1] == f"the chain: done in {tmp_path}/"
    rows = R.plan(tmp_path)
    assert [r["state"] for r in rows] == ["done"] * len(BUILT)
    assert "0 s left to run" in R.format_plan(rows, tmp_path)
    order.clear()
    R.run(tmp_path, execute=fake, echo=lambda s: None)
    assert order == []
    # a killed agent run (no final.pt, a checkpoint): resumed with train's --resume
    (tmp_path / "agent/final.pt").unlink()
    _write(tmp_path / "agent/checkpoints/latest.pt", "")
    agent = next(s for s in R.STAGES if s.name == "agent")
    assert R.stage_state(agent, tmp_path) == "partial (resumes)"
    calls = []
    with pytest.raises(R.StageError, match="stage agent-ft is stale: older than the outputs of agent"):
        R.run(tmp_path, execute=lambda argv: calls.append(argv) or _materialise(agent, tmp_path) or 0,
              echo=lambda s: None)
    assert calls == [agent.command(tmp_path) + ["--resume"]]  # then the fine-tune, made from the old agent, is refused


@pytest.mark.slow
def test_the_stages_ask_for_what_the_code_makes(tmp_path, monkeypatch):
    """The configurations the stages check are those the commands write, and the scenes and grid
    points they list are the code's."""
    import dataclasses
    import inspect

    from autophoto.aesthetics.datagen import make_cpc_like
    from autophoto.aesthetics.recipe import recipe
    from autophoto.agents import ppo
    from autophoto.agents.imitation import IMITATION_PRESETS
    from autophoto.cli import parse_command
    from autophoto.evaluation.ablate import AblationConfig, point_name
    from autophoto.evaluation.protocol import scene_keys
    from autophoto.world.scenes import split_seeds

    def norm(d):
        return json.loads(json.dumps(d, default=str))

    st = {s.name: s for s in R.STAGES}
    root = "runs/r"
    # the agent in two parts (400k, then 200k from its final.pt), the imitation policy
    assert norm(ppo.preset("cpu").to_json()) == st["agent"].expected_config(root)
    ft = parse_command(st["agent-ft"].command(root))
    assert (ft.agent.init_from, ft.agent.total_steps) == (f"{root}/agent/final.pt", 200_000)
    want_ft = ppo.preset("cpu", total_steps=200_000, init_from=f"{root}/agent/final.pt")
    assert norm(want_ft.to_json()) == st["agent-ft"].expected_config(root)
    assert norm(IMITATION_PRESETS["cpu"].to_json()) == st["imitation"].expected_config(root)
    cpu = recipe("cpu", quick=False)
    # the pretrained models: the cpu recipe on the pretraining sets; then the fine-tunes
    for name, mode in (("aesthetic-pretrain", "full"), ("ven-pretrain", "ven")):
        train = norm(dataclasses.asdict(dataclasses.replace(cpu["train"], mode=mode)))
        want = st[name].expected_config(root)
        assert {k: train.get(k) for k in want} == want, name
    for name, mode, init in (("aesthetic", "full", R.PRE_AESTHETIC), ("ven", "ven", R.PRE_VEN)):
        a = parse_command(st[name].command(root))
        assert (a.iterations, a.lr, a.warmup, a.init) == (1500, 3e-4, 50, init.format(root=root)), name
        train = norm(dataclasses.asdict(dataclasses.replace(cpu["train"], mode=mode, iterations=1500, lr=3e-4,
                                                            warmup=50, init=init.format(root=root))))
        want = st[name].expected_config(root)
        assert {k: train.get(k) for k in want} == want, name
    from autophoto.aesthetics import datagen

    data = cpu["data"]
    for stage, world in (("data-ava-pretrain", 1), ("data-ava", None)):
        argv = st[stage].command(root)
        ava = datagen.build_parser().parse_args(argv[2:]) if world else parse_command(argv)
        assert (ava.n, ava.size, ava.seed, ava.split) == (data["ava_n"], data["size"], 0, "apartments/train")
    for stage, world in (("data-cpc-pretrain", 1), ("data-cpc", None)):
        argv = st[stage].command(root)
        cpc = datagen.build_parser().parse_args(argv[2:]) if world else parse_command(argv)
        assert (cpc.n, [cpc.width, cpc.height]) == (data["cpc_n"], list(data["cpc_size"]))
    cpc = parse_command(st["data-cpc"].command(root))
    defaults = inspect.signature(make_cpc_like).parameters  # what aesthetics train's ensure_sets passes
    assert (cpc.hfov, cpc.crops, cpc.annotators) == tuple(
        defaults[k].default for k in ("hfov_deg", "n_crops", "n_annotators"))
    assert st["data-ava-pretrain"].expected_config(root) == {"split": "apartments/train", "n": data["ava_n"],
                                                             "seed": 0, "size": data["size"], "world": 1}
    assert st["data-ava"].expected_config(root) == {"split": "apartments/train", "n": data["ava_n"], "seed": 0,
                                                    "size": data["size"]}
    assert st["data-cpc"].expected_config(root)["size"] == list(data["cpc_size"])
    assert [s for _, s in ppo.preset("cpu").env.scenes] == list(R.TRAIN_SCENES) == list(split_seeds("apartments/train")[1][:32])
    assert R.TEST_APARTMENTS == split_seeds("apartments/test")[1] and R.TEST_LOFTS == split_seeds("lofts/test")[1]
    t2 = parse_command(st["table2"].command(root))
    assert st["table2"].expected_config(root)["scenes"] == [list(k) for k in scene_keys(t2.split)]
    assert st["table2"].expected_config(root)["episodes_per_scene"] == t2.episodes_per_scene == 100
    assert st["table2"].expected_config(root)["env_kwargs"] == {}
    study = parse_command(st["study"].command(root))
    want = st["study"].expected_config(root)
    assert (want["n_pairs"], want["n_participants"], want["method"]) == (study.photos, study.participants, study.method)
    assert list(R.ABLATION_POINTS) == [point_name(v, s) for v, s in AblationConfig().points()]
    from autophoto.aesthetics.loss_ablation import LossAblationConfig

    assert st["aes-loss-ablation"].expected_config(root) == norm(LossAblationConfig().to_json())
    # the grid configuration `autophoto ablate` builds from the stage's command (what ablate.json stores)
    import autophoto.evaluation.ablate as A
    from autophoto.cli import main

    seen = []
    monkeypatch.setattr(A, "ablate", lambda cfg, out, **kw: seen.append(cfg) or {"variants": {}})
    assert main(st["table3"].command(tmp_path)) == 0
    assert norm(seen[0].to_json()) == st["table3"].expected_config(tmp_path)


# ------------------------------------------------------------------------------ the command line, make, README
def test_the_cli_plans_and_refuses_quick_mode(tmp_path, capsys, monkeypatch):
    from autophoto.cli import main

    assert main(["reproduce", "--plan", "--root", str(tmp_path / "r"), "--only", "agent", "table2"]) == 0
    out = capsys.readouterr().out
    assert "autophoto reproduce: 2 stages" in out and " agent " in out and " table2 " in out and " study " not in out
    assert not (tmp_path / "r").exists()
    monkeypatch.setenv("AUTOPHOTO_QUICK", "1")
    assert main(["reproduce", "--root", str(tmp_path / "r")]) == 2
    assert "AUTOPHOTO_QUICK=1 shrinks every recipe" in capsys.readouterr().err
    assert main(["reproduce", "--plan", "--only", "no-such-stage"]) == 2
    assert "no-such-stage" in capsys.readouterr().err


@pytest.mark.slow
def test_make_reproduce_plan_runs_in_seconds_and_exits_0(tmp_path):
    t0 = time.monotonic()
    out = subprocess.run(["make", "-s", "reproduce", "PLAN=1", f"ROOT={tmp_path / 'r'}"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert time.monotonic() - t0 < 10
    assert f"total: {R.format_duration(R.total_s(R.STAGES))}" in out.stdout
    assert all(f" {s.name} " in out.stdout for s in R.STAGES)
    assert not (tmp_path / "r").exists()


def test_the_readme_gives_the_make_line_and_its_page_the_total():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "make reproduce" in readme and "make reproduce PLAN=1" in readme
    assert "](docs/results/reproduce.md)" in readme
    page = (ROOT / "docs" / "results" / "reproduce.md").read_text(encoding="utf-8")
    assert "make reproduce" in page and "make reproduce PLAN=1" in page
    assert f"{R.format_duration(R.total_s(R.STAGES))} on our 2-core CPU" in page
