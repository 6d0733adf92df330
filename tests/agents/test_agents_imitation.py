"""The Imitation Learning baseline: Greedy demonstrations, the BC policy, training with resume,
acting through PPOAgent's episode loops, saving and loading. Everything tiny (random scorer,
32 px views, banks of 60)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import torch

import autophoto  # noqa: F401
from autophoto.aesthetics.model import ModelPreset, Scorer, make_model
from autophoto.agents import imitation as IM
from autophoto.agents.imitation import BCPolicy, Demos, ImitationAgent
from autophoto.agents.ppo import CheckpointError, PPOAgent
from autophoto.constants import CAPTURE_ACTION, N_ACTIONS

torch.set_num_threads(1)

SCENES = [("apartments", 1000), ("apartments", 1001)]
TINY = dict(bank_size=60, size=32, progress=False)


@pytest.fixture(scope="module")
def banks(tmp_path_factory):
    return tmp_path_factory.mktemp("banks")


@pytest.fixture(scope="module")
def demos(scorer, banks, tmp_path_factory):
    out = tmp_path_factory.mktemp("demos") / "demos.npz"
    IM.generate_demos(SCENES, 2, scorer=scorer, bank_cache=banks, **TINY)  # banks and renderers warm
    t0 = time.perf_counter()
    d = IM.generate_demos(SCENES, 6, scorer=scorer, seed=1, bank_cache=banks, out=out, **TINY)
    d.info["test_seconds"] = time.perf_counter() - t0
    print(f"\n[imitation] 6 demos in {d.info['test_seconds']:.2f} s ({d.info['test_seconds'] / 6:.3f} s/demo, "
          f"{int(d.attempts.sum())} attempts, mean length {d.lengths.mean():.1f})")
    d.info["out"] = str(out)
    return d


def _synthetic(n=20, dim=6, seed=0, n_actions=N_ACTIONS) -> Demos:
    """Sequences whose action is the argmax of the first 4 features (learnable per step)."""
    rng = np.random.default_rng(seed)
    eps = []
    for _ in range(n):
        length = int(rng.integers(2, 7))
        obs = rng.normal(size=(length, dim)).astype(np.float32)
        eps.append(dict(obs=obs, actions=obs[:, :4].argmax(1), scores=np.zeros(length), family="apartments", seed=0,
                        scene_index=0, start_pose=(0.0, 0.0, 0), final_pose=(0.0, 0.0, 0), start_score=0.0,
                        final_score=1.0, tau=0.5))
    return Demos.from_episodes(eps, dim, [n], {"config": {"n_actions": n_actions}})


# --- demonstrations -------------------------------------------------------------------------
@pytest.mark.slow
def test_demos_are_successful_greedy_climbs(demos):
    assert len(demos) == 6 and demos.obs.dtype == np.float16 and demos.actions.dtype == np.int64
    assert demos.info["complete"] and demos.attempts.sum() >= 6
    assert np.bincount(demos.scene_index, minlength=2).tolist() == [3, 3]  # spread evenly over the scenes
    for i in range(len(demos)):
        a, b = demos.offsets[i], demos.offsets[i + 1]
        acts, scores = demos.actions[a:b], demos.scores[a:b]
        assert acts[-1] == CAPTURE_ACTION and not np.any(acts[:-1] == CAPTURE_ACTION)
        assert np.all(np.diff(scores) > 0)  # every move is a strict improvement (Greedy)
        assert demos.final_score[i] == pytest.approx(scores[-1], abs=1e-5)
        assert demos.final_score[i] > demos.tau[i]  # only views beating tau are kept
        assert demos.start_score[i] == pytest.approx(scores[0], abs=1e-5)


@pytest.mark.slow
def test_failed_demos_are_dropped_and_the_cap_is_clear(scorer, banks, monkeypatch):
    from autophoto.agents import baselines

    orig = baselines.Greedy.run_episode

    def failing(self, env, budget, rng):
        info = orig(self, env, budget, rng)
        info["success"] = False
        return info

    monkeypatch.setattr(baselines.Greedy, "run_episode", failing)
    monkeypatch.setattr(IM, "MAX_ATTEMPTS_FACTOR", 2)
    with pytest.raises(RuntimeError, match=r"only 0 of its 1 demonstrations .* 0 of 2 demonstrations found"):
        IM.generate_demos(SCENES, 2, scorer=scorer, bank_cache=banks, **TINY)


@pytest.mark.slow
def test_generation_resumes_and_refuses_other_arguments(scorer, banks, demos, tmp_path, monkeypatch):
    from autophoto.agents import baselines

    out = tmp_path / "d.npz"
    orig, calls = baselines.Greedy.run_episode, [0]

    def interrupted(self, env, budget, rng):
        calls[0] += 1
        if calls[0] == 5:
            raise KeyboardInterrupt
        return orig(self, env, budget, rng)

    monkeypatch.setattr(baselines.Greedy, "run_episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        IM.generate_demos(SCENES, 6, scorer=scorer, seed=1, bank_cache=banks, out=out, checkpoint_every=1, **TINY)
    partial = tmp_path / "d.partial.npz"
    assert partial.exists() and not out.exists()
    assert len(Demos.load(partial)) <= 4
    monkeypatch.setattr(baselines.Greedy, "run_episode", orig)
    with pytest.raises(ValueError, match="other arguments.*n_demos"):
        IM.generate_demos(SCENES, 7, scorer=scorer, seed=1, bank_cache=banks, out=out, **TINY)
    d = IM.generate_demos(SCENES, 6, scorer=scorer, seed=1, bank_cache=banks, out=out, **TINY)
    assert out.exists() and not partial.exists()
    for k in ("obs", "actions", "offsets", "start_pose", "attempts"):
        np.testing.assert_array_equal(getattr(d, k), getattr(demos, k))  # resumed == uninterrupted
    again = IM.generate_demos(SCENES, 6, scorer=scorer, seed=1, bank_cache=banks, out=out, **TINY)
    np.testing.assert_array_equal(again.obs, d.obs)  # a finished file is just loaded


@pytest.mark.slow
def test_demos_round_trip_and_bad_files(demos, tmp_path):
    p = demos.save(tmp_path / "x.npz")
    d = Demos.load(p)
    for k in IM._DEMO_ARRAYS:
        np.testing.assert_array_equal(getattr(d, k), getattr(demos, k))
    assert d.info["config"] == demos.info["config"] and d.fingerprint() == demos.fingerprint()
    (tmp_path / "bad.npz").write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="corrupt"):
        Demos.load(tmp_path / "bad.npz")
    (tmp_path / "trunc.npz").write_bytes(p.read_bytes()[:200])
    with pytest.raises(ValueError, match="corrupt"):
        Demos.load(tmp_path / "trunc.npz")
    with pytest.raises(FileNotFoundError, match="generate_demos"):
        Demos.load(tmp_path / "missing.npz")


# --- the policy -----------------------------------------------------------------------------
def test_policy_shapes_and_padding_is_masked():
    torch.manual_seed(0)
    pol = BCPolicy(6)
    assert pol.pre[0].out_features == 512 and pol.lstm.hidden_size == 256
    assert [m.out_features for m in pol.mlp if isinstance(m, torch.nn.Linear)] == [256, 256, 128]
    assert pol.action_net.out_features == N_ACTIONS
    obs = torch.randn(3, 5, 6)
    lengths = torch.tensor([5, 2, 3])
    logits, (h, c) = pol(obs, lengths)
    assert logits.shape == (3, 5, N_ACTIONS) and h.shape == c.shape == (1, 3, 256)
    # changing the padded observations changes neither valid logits nor the final state
    obs2 = obs.clone()
    obs2[1, 2:] = 100.0
    logits2, (h2, _) = pol(obs2, mask=torch.arange(5)[None] < lengths[:, None])
    valid = torch.arange(5)[None] < lengths[:, None]
    assert torch.allclose(logits[valid], logits2[valid], atol=1e-6) and torch.allclose(h, h2, atol=1e-6)
    # the final state is the state after each sequence's last valid step
    _, (h_1, _) = pol(obs[1:2, :2])
    assert torch.allclose(h[:, 1], h_1[:, 0], atol=1e-6)
    # changing the padded targets leaves the loss unchanged
    tg = torch.randint(0, N_ACTIONS, (3, 5))
    tg2 = tg.clone()
    tg2[~valid] = (tg2[~valid] + 1) % N_ACTIONS
    l1, c1, n1 = IM.sequence_loss(logits, tg, lengths)
    l2, c2, n2 = IM.sequence_loss(logits, tg2, lengths)
    assert l1.item() == l2.item() and (c1, n1) == (c2, n2) and n1 == 10
    # one step at a time (the agent) gives the sequence's logits; episode_start resets the state
    state, outs = None, []
    for t in range(5):
        lg, state = pol.step(obs[:, t], state, np.full(3, t == 0))
        outs.append(lg)
    assert torch.allclose(torch.stack(outs, 1), pol(obs)[0], atol=1e-5)
    lg_reset, _ = pol.step(obs[:, 0], state, np.ones(3, bool))
    assert torch.allclose(lg_reset, outs[0], atol=1e-6)
    with pytest.raises(ValueError, match="prefix"):
        pol(obs, mask=torch.tensor([[1, 0, 1, 0, 0]] * 3, dtype=torch.bool))


def test_train_bc_learns_a_function_of_the_observation():
    d = _synthetic()
    pol, log = IM.train_bc(d, epochs=12, lr=3e-3, batch_size=8, val_fraction=0.1, progress=False)
    assert len(log) == 12 and log[-1]["train_loss"] < 0.5 * log[0]["train_loss"]
    assert log[-1]["train_accuracy"] >= 0.9 and log[-1]["val_accuracy"] is not None
    assert log[1]["lr"] == pytest.approx(3e-3 * 0.95)  # exponential decay per epoch
    assert not pol.training


def test_train_bc_resume_equals_straight_run(tmp_path):
    d = _synthetic(seed=1)
    kw = dict(lr=1e-3, batch_size=8, seed=3, progress=False)
    straight, log4 = IM.train_bc(d, epochs=4, **kw)
    IM.train_bc(d, epochs=2, out=tmp_path, **kw)
    with pytest.raises(CheckpointError, match="resume"):
        IM.train_bc(d, epochs=4, out=tmp_path, **kw)
    with pytest.raises(CheckpointError, match="other data or settings"):
        IM.train_bc(d, epochs=4, out=tmp_path, resume=True, **{**kw, "lr": 2e-3})
    resumed, log = IM.train_bc(d, epochs=4, out=tmp_path, resume=True, **kw)
    for (k, a), b in zip(straight.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), k
    assert [r["train_loss"] for r in log] == [r["train_loss"] for r in log4]
    (tmp_path / "bc_checkpoint.pt").write_bytes(b"junk")
    with pytest.raises(CheckpointError, match="corrupt"):
        IM.train_bc(d, epochs=5, out=tmp_path, resume=True, **kw)


# --- acting, saving -------------------------------------------------------------------------
@pytest.mark.slow
def test_imitation_agent_runs_through_ppo_episode_loops(scorer, banks, demos):
    from autophoto.env.photo_env import AutoPhotoEnv
    from autophoto.env.vector import BatchedAutoPhotoVecEnv
    from autophoto.evaluation.protocol import start_states

    pol, _ = IM.train_bc(demos, epochs=1, progress=False)
    agent = ImitationAgent(pol)
    assert isinstance(agent, PPOAgent) and agent.name == "imitation" and not agent.deterministic
    env = AutoPhotoEnv(scenes=SCENES, scorer=scorer, bank_cache=banks, bank_size=60, size=32, mode="eval",
                       max_actions=10)
    env.reset(seed=0)
    info = agent.run_episode(env)
    assert 1 <= info["steps"] <= 10 and "final_score" in info and info["budget_rule"] == "agent"
    env.close()
    vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, scenes=SCENES, mode="eval", bank_size=60, bank_cache=banks,
                                 size=32, max_actions=6)
    starts = start_states(SCENES[0], 3, seed=0)
    infos = ImitationAgent(pol, deterministic=True).run_vec(vec, starts)
    assert len(infos) == 3 and all(1 <= i["steps"] <= 6 and "success" in i for i in infos)
    vec.close()
    with pytest.raises(ValueError, match="features"):
        agent.act(np.zeros((1, 7), np.float32), None, np.ones(1, bool))


def test_save_load_policy_round_trip(tmp_path):
    torch.manual_seed(0)
    pol = BCPolicy(6)
    p = IM.save_policy(pol, tmp_path / "imitation.pt", {"command": "test", "metrics": {"val_accuracy": 0.5}})
    card = json.loads((tmp_path / "imitation.json").read_text())
    assert card["command"] == "test" and "torch" in card["versions"]
    back = IM.load_policy(p)
    # the JSON card adds the file's SHA-256 (the copy inside the file cannot hold its own hash)
    assert {**back.card, "sha256": card["sha256"]} == card and (back.obs_dim, back.n_actions) == (6, N_ACTIONS)
    for (k, a), b in zip(pol.state_dict().items(), back.state_dict().values()):
        assert b.dtype == torch.float32 and torch.equal(a.half().float(), b), k
    raw = torch.load(p, weights_only=True)
    assert all(v.dtype == torch.float16 for v in raw["state_dict"].values())
    raw["obs_dim"] = 7
    torch.save(raw, tmp_path / "shapes.pt")
    with pytest.raises(ValueError, match="wrong shapes"):
        IM.load_policy(tmp_path / "shapes.pt")
    (tmp_path / "bad.pt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="corrupt"):
        IM.load_policy(tmp_path / "bad.pt")
    with pytest.raises(FileNotFoundError, match="imitation_recipe"):
        IM.load_policy(tmp_path / "nope.pt")
    with pytest.raises(TypeError, match="JSON"):
        IM.save_policy(pol, tmp_path / "x.pt", {"bad": object()})


@pytest.mark.slow
def test_recipe_writes_a_policy_the_evaluation_loads(scorer, banks, tmp_path):
    from autophoto.evaluation.methods import make_method

    assert IM.IMITATION_PRESETS["paper"].n_demos == 17_000 and IM.IMITATION_PRESETS["paper"].epochs == 50
    path = IM.imitation_recipe(tmp_path, preset="cpu", scorer=scorer, bank_cache=banks, progress=False,
                               n_demos=4, epochs=2, env={"scenes": tuple(SCENES), "bank_size": 60, "size": 32})
    assert path == tmp_path / "imitation.pt" and (tmp_path / "demos.npz").exists()
    card = json.loads((tmp_path / "imitation.json").read_text())
    assert card["data"]["n_demos"] == 4 and card["epochs"] == 2 and card["config"]["lr"] == 1e-4
    assert card["metrics"]["train_loss"] > 0 and card["seed"] == 0
    method = make_method("imitation", imitation=path)
    assert isinstance(method, ImitationAgent) and method.policy.obs_dim == 120
    # it knows the aesthetic model its demonstrations were recorded with, and the evaluation
    # refuses it on another model's features
    from autophoto.agents.common import check_scorer

    assert method.scorer_hash == card["data"]["scorer"] == scorer.hash
    check_scorer(method, scorer)
    torch.manual_seed(1)
    other = Scorer(make_model(ModelPreset("tiny", 8, 32)))
    with pytest.raises(ValueError, match="trained on the features"):
        check_scorer(method, other)
    assert ImitationAgent(method.policy, scorer_hash="abc").scorer_hash == "abc"
    assert ImitationAgent(BCPolicy(6)).scorer_hash is None  # unknown origin: not checked
    with pytest.raises(ValueError, match="known presets"):
        IM.imitation_recipe(tmp_path, preset="huge")


def test_ship_needs_a_recorded_table2_and_keeps_it(tmp_path):
    from autophoto.cards import read_card, write_card

    torch.manual_seed(0)
    src = IM.save_policy(BCPolicy(6), tmp_path / "run" / "imitation.pt", {"command": "train it"})
    with pytest.raises(ValueError, match="record-cards"):
        IM.ship(src, tmp_path / "shipped.pt")  # no Table II yet: nothing written
    assert not (tmp_path / "shipped.pt").exists()
    card = read_card(src)
    t2 = {"episodes_per_scene": 100, "imitation": {"apartments": {"success_rate": 0.35}}}
    write_card(src, card.replace(metrics={"table2": t2}))  # what `autophoto evaluate --record-cards` does: the JSON card only
    out = IM.ship(src, tmp_path / "shipped.pt", notes="why", choices_made_on="apartments/val")
    back = IM.load_policy(out)  # verified against the new card's checksum
    shipped = read_card(out)
    assert shipped.metrics["table2"]["episodes_per_scene"] == 100 and back.card["metrics"] == shipped.metrics
    assert shipped.notes == "why" and shipped.choices_made_on == "apartments/val"
    assert shipped.command == "train it" and shipped.kind == "imitation" and shipped.artifact == "shipped.pt"
    for a, b in zip(IM.load_policy(src).state_dict().values(), back.state_dict().values()):
        assert torch.equal(a, b)
    with pytest.raises(ValueError, match="already"):
        IM.ship(out, out)


# the paper imitation preset's config as the flat form (schema 1) of earlier versions wrote it
FLAT_PAPER_IMITATION = json.loads('{"preset": "paper", "n_demos": 17000, "scenes": [], "seed": 0, "bank_size": 2000, "size": 128, "max_moves": 40, "features": "multi", "epochs": 50, "lr": 0.0001, "decay": 0.95, "batch_size": 64, "val_fraction": 0.1}')


def test_a_flat_imitation_config_migrates_to_the_equal_nested_one():
    from autophoto.env.config import SCHEMA, EnvConfig

    nested = IM.ImitationConfig.migrate(FLAT_PAPER_IMITATION)
    assert nested["schema"] == SCHEMA and "scenes" not in nested and nested["batch_size"] == 64
    assert IM.ImitationConfig.from_json(FLAT_PAPER_IMITATION) == IM.IMITATION_PRESETS["paper"]
    assert IM.IMITATION_PRESETS["paper"].env == EnvConfig()  # the whole apartments/train split
    # a flat config without scenes had the cpu preset's 32; its other settings land in the env
    flat = {k: v for k, v in FLAT_PAPER_IMITATION.items() if k != "scenes"}
    got = IM.ImitationConfig.from_json({**flat, "size": 64, "env_settings": {"tau_rule": "radius"}})
    assert got.env == IM.IMITATION_PRESETS["cpu"].env.replace(size=64, tau_rule="radius")
