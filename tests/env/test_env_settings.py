"""EnvConfig as flat settings (autophoto.env.settings), nested in the agent, imitation and evaluation
configs, and the ``--env.*`` options the CLI generates from the dataclasses."""

from __future__ import annotations

import dataclasses
import json

import pytest

import autophoto  # noqa: F401
from autophoto.env import settings as S
from autophoto.env.config import EnvConfig, env_to_json
from autophoto.env.rewards import RewardConfig

KEY = ("apartments", 1000)


# --- applying -------------------------------------------------------------------------------------
def test_every_field_is_a_setting_applied_by_the_config():
    names = [f.name for f in dataclasses.fields(EnvConfig)]
    assert set(names) <= set(S.keys())
    assert {f"reward.{f.name}" for f in dataclasses.fields(RewardConfig)} <= set(S.keys())
    for name in names:  # the default of every field applies as itself
        assert S.apply(EnvConfig(), {name: getattr(EnvConfig(), name)}) == EnvConfig(), name
    assert S.apply(EnvConfig(), {"reward.time_penalty": False}).reward.time_penalty is False
    assert S.apply(EnvConfig(), {"scenes": [["apartments", 3]]}).scenes == (("apartments", 3),)
    assert S.choices()["mode"] == ("train", "eval") and S.choices()["features"] == ("multi", "last")


@pytest.mark.parametrize("setting, words", [
    ({"foo": 1}, ["'foo'", "tau_k", "reward.time_penalty"]),
    ({"mode": "test"}, ["mode", "train, eval"]),
    ({"features": "best"}, ["features", "multi, last"]),
    ({"n_actions": 7}, ["n_actions", "9, 5"]),
    ({"reward.exploration_decay": 2}, ["reward.exploration_decay", "(0, 1]"]),
    ({"tau_k": 0}, ["tau_k", "[1, 100000]"]),
])
def test_bad_settings_name_the_key_and_the_fix(setting, words):
    with pytest.raises(S.SettingError) as e:
        S.apply(EnvConfig(), setting)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_apply_and_changes_round_trip():
    cfg = S.apply(EnvConfig(), {"tau_k": 50, "reward.time_penalty": False, "reward.success": 2.0})
    assert cfg == dataclasses.replace(EnvConfig(), tau_k=50, reward=RewardConfig(time_penalty=False, success=2.0))
    assert S.changes(cfg) == {"reward.time_penalty": False, "reward.success": 2.0, "tau_k": 50}
    assert S.changes(EnvConfig()) == {}
    assert S.apply(EnvConfig(), S.changes(cfg)) == cfg
    assert S.apply(EnvConfig(), {"reward": {"exploration": False}}).reward == RewardConfig(exploration=False)
    with pytest.raises(S.SettingError, match="unknown environment setting 'bank_sise'"):
        S.apply(EnvConfig(), {"bank_sise": 3})


# --- nested in the agent, imitation and evaluation configs -------------------------------------------
def test_agent_config_nests_the_env():
    from autophoto.agents.ppo import PRESETS, SHIPPED_AGENT, AgentConfig

    cpu = PRESETS["cpu"]
    assert cpu.to_json()["env"] == json.loads(json.dumps(env_to_json(cpu.env)))
    card = json.loads(SHIPPED_AGENT.with_suffix(".json").read_text(encoding="utf-8"))
    # a card of the flat form, compared after migrating it
    # (the flat form left env_workers out at 1)
    assert {**AgentConfig.migrate(card["config"]), "env_workers": 1} == json.loads(json.dumps(AgentConfig.from_json(
        card["config"]).to_json()))
    cfg = cpu.with_env({"tau_k": 50, "reward.time_penalty": False, "bank_size": 77,
                        "reward.time_penalty_coef": 0.01})
    assert (cfg.env.reward.time_penalty, cfg.env.bank_size, cfg.env.tau_k) == (False, 77, 50)
    env = cfg.env_config(bank_cache="banks")
    assert env.tau_k == 50 and env.bank_size == 77 and env.reward == RewardConfig(time_penalty=False,
                                                                                   time_penalty_coef=0.01)
    assert AgentConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    whole = cpu.with_env({"split": "apartments/train"})
    assert whole.env.scenes is None and whole.env_config().scene_keys() == [("apartments", s) for s in range(61)]
    with pytest.raises(S.SettingError, match="env.mode: training runs in mode 'train'"):
        cpu.with_env({"mode": "eval"})
    with pytest.raises(ValueError, match="tau_rule"):
        cpu.with_env({"tau_rule": "nearest"})


def test_imitation_config_nests_the_env():
    from autophoto.agents import imitation as IM
    from autophoto.evaluation.methods import SHIPPED_IMITATION

    cpu = IM.IMITATION_PRESETS["cpu"]
    card = json.loads(SHIPPED_IMITATION.with_suffix(".json").read_text(encoding="utf-8"))
    assert IM.ImitationConfig.from_json(card["config"]) == cpu  # the flat form, migrated
    assert IM.ImitationConfig.migrate(card["config"]) == cpu.to_json()
    env = cpu.env_config(bank_cache="banks", progress=False)
    assert env == EnvConfig(scenes=tuple(cpu.scene_keys()), mode="eval", bank_cache="banks", progress=False)
    cfg = cpu.with_env({"tau_rule": "radius", "size": 64, "split": "apartments/test"})
    assert cfg.env.size == 64 and cfg.scene_keys() == [("apartments", s) for s in range(1000, 1020)]
    assert cfg.env_config().tau_rule == "radius" and cfg.to_json()["env"]["tau_rule"] == "radius"
    assert IM.ImitationConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(S.SettingError, match="mode 'eval'"):
        cpu.with_env({"mode": "train"})


def test_the_protocol_derives_its_envs_from_the_recorded_config(tmp_path):
    from autophoto.evaluation import protocol as P

    env, recorded = P.protocol_env(tmp_path, 60, 32, {"reward": RewardConfig(time_penalty=False), "tau_k": 7})
    assert recorded == {"reward.time_penalty": False, "tau_k": 7}  # JSON (the old code could not record it)
    assert P.protocol_env(tmp_path, env_kwargs={"features": "last"})[1] == {"features": "last"}
    config = {"bank_size": 60, "size": 32, "env_kwargs": recorded}
    got = P.env_config(config, KEY, tmp_path, {"n_actions": 5})
    assert got == EnvConfig(scenes=(KEY,), mode="eval", bank_cache=tmp_path, bank_size=60, size=32, tau_k=7,
                            n_actions=5, reward=RewardConfig(time_penalty=False))
    assert env == dataclasses.replace(got, scenes=None, n_actions=9)
    with pytest.raises(ValueError, match="protocol's own"):
        P.protocol_env(tmp_path, env_kwargs={"mode": "train"})


@pytest.mark.slow
def test_evaluate_records_and_uses_the_settings(scorer, bank_dir):
    from autophoto.agents.baselines import make_baseline
    from autophoto.evaluation import protocol as P

    kw = dict(scorer=scorer, bank_cache=bank_dir, progress=False)

    def config(env_kwargs=None):
        return P.eval_config([KEY], env_kwargs, bank_size=60, size=32, episodes_per_scene=1, n_envs=1)

    res = P.evaluate({"random": make_baseline("random")}, config({"max_actions": 40}), **kw)
    assert config({"max_actions": 40}).env == EnvConfig(scenes=(KEY,), bank_size=60, size=32, max_actions=40)
    assert res["config"]["env_kwargs"] == {"max_actions": 40}
    plain = P.evaluate({"random": make_baseline("random")}, config(), **kw)
    assert plain["config"]["env_kwargs"] == {}


def test_demonstrations_record_settings_beyond_their_own():
    from autophoto.agents import imitation as IM

    env = IM.demo_env_config([KEY], bank_cache=None, bank_size=60, size=32, progress=False)
    assert env == EnvConfig(scenes=(KEY,), mode="eval", bank_size=60, bank_cache=None, size=32)
    assert IM.demo_env_config([KEY], tau_k=9).tau_k == 9


# --- the CLI ------------------------------------------------------------------------------------------
ENV_COMMANDS = (["train", "--out", "x"], ["evaluate"], ["study"], ["imitation", "train", "--out", "x"],
                ["capture"])


def _env_of(cmd):
    """The EnvConfig a parsed env command holds."""
    for path in ("agent.env", "imitation.env", "env"):
        obj = cmd
        try:
            for part in path.split("."):
                obj = getattr(obj, part)
        except AttributeError:
            continue
        return obj
    raise AssertionError(f"{cmd} holds no env")


def _flag(name: str, default) -> str:
    flag = name.replace("_", "-")
    if isinstance(default, bool):
        return flag if not default else "no-" + flag
    return flag


def test_every_env_config_field_is_an_option_of_every_env_command():
    """A new EnvConfig (or RewardConfig) field needs no CLI code: it is an --env.* option of every
    command that builds environments, in its help, and parsed into the command's env."""
    from autophoto import cli

    for cmd in ENV_COMMANDS:
        words = tuple(w for w in cmd if not w.startswith("-") and w != "x")
        help_text = cli.help_text(words, columns=400)
        for f in dataclasses.fields(EnvConfig):
            if f.name != "reward":
                assert f"--env.{_flag(f.name, getattr(EnvConfig(), f.name))}" in help_text, (cmd, f.name)
        for f in dataclasses.fields(RewardConfig):
            assert f"--env.reward.{_flag(f.name, getattr(RewardConfig(), f.name))}" in help_text, (cmd, f.name)
        env = _env_of(cli.parse_command([*cmd, "--env.tau-k", "50", "--env.reward.no-time-penalty",
                                         "--env.reward.success", "2"]))
        assert (env.tau_k, env.reward.time_penalty, env.reward.success) == (50, False, 2.0), cmd


def test_option_errors_are_one_line_naming_the_option(capsys):
    from conftest import usage_error

    err = usage_error(["train", "--out", "x", "--env.tau-k", "abc"], capsys)
    assert "--env.tau-k" in err and "abc" in err
    err = usage_error(["train", "--out", "x", "--env.tau-k", "0"], capsys)
    assert "tau_k must be an integer in [1, 100000], got 0" in err  # the config's own check
    err = usage_error(["evaluate", "--env.time-penalty", "0"], capsys)
    assert "Unrecognized options: --env.time-penalty" in err


def test_train_options_reach_the_agent_config(monkeypatch, tmp_path):
    from autophoto import cli
    from autophoto.agents import ppo

    seen = {}

    def fake_train(cfg, out, **kw):
        seen.update(cfg=cfg, **kw)
        raise KeyboardInterrupt  # stop here: nothing is trained

    monkeypatch.setattr(ppo, "train", fake_train)
    out = str(tmp_path / "run")
    assert cli.main(["train", "--out", out, "--env.reward.no-time-penalty", "--env.tau-k", "50",
                     "--total-steps", "1000", "--preset", "paper-cpu"]) == 130
    cfg = seen["cfg"]
    assert cfg.env.reward.time_penalty is False and cfg.env.tau_k == 50 and not seen["overwrite"]
    assert cfg.total_steps == 1000 and cfg.preset == "paper-cpu" and cfg.milestones == ppo.PAPER_CPU.milestones
    assert cli.main(["train", "--out", out, "--overwrite"]) == 130 and seen["overwrite"]
    assert seen["cfg"] == ppo.CPU


def test_fixed_settings_are_refused_before_any_work(monkeypatch, tmp_path, capsys):
    from autophoto import cli
    from autophoto.agents import imitation, ppo
    from autophoto.evaluation import protocol as P
    from autophoto.viz import capture as viz_capture

    def no_work(*a, **k):
        raise AssertionError("work started before the bad setting was refused")

    for mod, name in ((ppo, "train"), (P, "evaluate"), (imitation, "generate_demos"), (viz_capture, "capture")):
        monkeypatch.setattr(mod, name, no_work)
    out = str(tmp_path / "o")
    for argv, word in ((["train", "--out", out, "--env.mode", "eval"], "mode"),
                       (["evaluate", "--env.scenes", "apartments", "1"], "scenes"),
                       (["study", "--env.mode", "eval"], "mode"),
                       (["imitation", "train", "--out", out, "--env.bank-cache", "x"], "--bank-cache"),
                       (["capture", "--out", out, "--env.split", "lofts/test"], "--family")):
        assert cli.main(argv) == 2, argv
        assert word in capsys.readouterr().err, argv
    assert not (tmp_path / "o").exists()


def test_evaluate_capture_and_imitation_pass_the_settings_on(monkeypatch, tmp_path):
    from autophoto import cli
    from autophoto.agents import imitation, ppo
    from autophoto.evaluation import protocol as P
    from autophoto.viz import capture as viz_capture

    seen = {}

    def stop(name):
        def fake(*a, **k):
            seen[name] = k
            raise KeyboardInterrupt
        return fake

    monkeypatch.setattr(P, "evaluate", stop("evaluate"))
    monkeypatch.setattr(viz_capture, "capture", stop("capture"))
    monkeypatch.setattr(imitation, "imitation_recipe", stop("imitation"))
    monkeypatch.setattr(ppo, "load_agent", lambda *a, **k: object())
    monkeypatch.setattr("autophoto.evaluation.methods.make_method", lambda *a, **k: object())
    assert cli.main(["evaluate", "--methods", "random", "--env.max-actions", "40"]) == 130
    assert seen["evaluate"]["config"].env.max_actions == 40
    assert cli.main(["capture", "--out", str(tmp_path / "c"), "--env.tau-k", "9"]) == 130
    assert seen["capture"]["env_kwargs"] == {"tau_k": 9}
    assert cli.main(["imitation", "train", "--out", str(tmp_path / "i"), "--env.reward.no-time-penalty"]) == 130
    assert seen["imitation"]["config"].env.reward.time_penalty is False
    assert "--env.reward.no-time-penalty" in seen["imitation"]["command"]


def test_the_command_line_page_shows_the_config_options():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "cli.md").read_text(encoding="utf-8")
    start = text.index("## Options from the configs")
    section = text[start:text.index("\n## ", start + 1)]
    assert "--env.reward.no-time-penalty" in section and "--env.tau-k" in section


def test_record_cards_refuses_an_evaluation_with_settings(tmp_path, monkeypatch, capsys):
    """A card keeps the paper's environment: an --env.* setting makes the evaluation nonstandard."""
    import shutil

    from autophoto import cli
    from autophoto.cli.evaluate import EvalOptions
    from autophoto.evaluation.methods import SHIPPED_IMITATION

    for src in (SHIPPED_IMITATION, SHIPPED_IMITATION.with_suffix(".json")):
        shutil.copyfile(src, tmp_path / src.name)
    card = (tmp_path / SHIPPED_IMITATION.name).with_suffix(".json")
    before = card.read_bytes()
    monkeypatch.setattr(EvalOptions, "evaluate", lambda *a, **k: pytest.fail("evaluated before the refusal"))
    argv = ["evaluate", "--methods", "imitation", "--imitation", str(tmp_path / SHIPPED_IMITATION.name),
            "--record-cards", "--split", "apartments/test", "--split", "lofts/test", "--episodes-per-scene", "20",
            "--env.tau-k", "50"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert 'environment settings {"tau_k": 50}' in err and "--record-nonstandard" in err
    assert card.read_bytes() == before
