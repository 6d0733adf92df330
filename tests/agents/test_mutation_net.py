"""The net under the refactor of issue 12: each test here fails on a mutation that the rest of
the suite let through (see tools/mutants.py, `make mutants`).

The paper's setup defaults themselves (K = 100, N = 2000, the 100-action cap, the 250-episode
scene switch) and that they reach the environment; the view the capture reward is judged on
(after moves, single and batched env); the exploration bonus counting the shared zeta; the
re-sampling of low training starts (and none in evaluation); PPO's hyperparameters and
activations as read from the built model. Only public behaviour: ``AutoPhotoEnv(...)`` keyword
arguments, ``reset`` / ``step`` / ``render``, the info dicts, and ``build_bank``'s cache (the env
and the test build the same bank file, so a bank of another size gives another tau).
"""

from __future__ import annotations

import numpy as np
import pytest

import autophoto  # noqa: F401
from autophoto import constants as C
from autophoto.aesthetics.model import ModelPreset, make_model
from autophoto.env.photo_env import AutoPhotoEnv, Counter
from autophoto.env.threshold import build_bank
from autophoto.world.navigation import Pose
from autophoto.world.scenes import make_scene

SCENES = [("apartments", 1000), ("apartments", 1001)]
SIZE = 32
MOVES = (0, 1, 2, 4, 5, 6, 7, 8)  # every action but CAPTURE


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Tiny models: one thread is as fast and does not spin-wait on a shared machine."""
    import torch

    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def _env(scorer, bank_dir, **kw):
    base = dict(scenes=SCENES, scorer=scorer, bank_cache=bank_dir, size=SIZE)
    base.update(kw)
    return AutoPhotoEnv(**base)


def _bank(scorer, bank_dir, scene_name: str, n: int):
    """The bank the env builds for ``scene_name`` with ``n`` views (the same cache file)."""
    family, seed = scene_name.split("/")
    return build_bank(make_scene(family, int(seed)), scorer.score, scorer.hash, n=n, cache_dir=bank_dir, size=SIZE,
                      progress=False)


def _knn_tau(bank, pose, k: int) -> float:
    """tau by hand: mean + population std of the k nearest bank views by position."""
    d2 = (bank.poses[:, 0] - pose.x) ** 2 + (bank.poses[:, 1] - pose.y) ** 2
    s = bank.scores[np.argsort(d2, kind="stable")[:k]]
    return float(s.mean() + s.std())


# ------------------------------------------------------------------ the paper's setup defaults
def test_paper_setup_constants():
    assert (C.TAU_K, C.VIEW_BANK_SIZE, C.MAX_EPISODE_ACTIONS, C.SCENE_SWITCH_EPISODES) == (100, 2000, 100, 250)
    assert C.RESAMPLE_TRIES == 10 and C.BASELINE_BUDGET_STEPS == 16
    assert (C.PPO_GAMMA, C.PPO_ENT_COEF) == (0.99, 0.01)
    from autophoto.agents.ppo import AgentConfig

    cfg = AgentConfig()
    assert (cfg.env.bank_size, cfg.env.max_actions, cfg.gamma, cfg.ent_coef) == (2000, 100, 0.99, 0.01)


@pytest.mark.slow
def test_default_bank_of_2000_and_tau_of_the_100_nearest_reach_the_env(scorer, bank_dir):
    env = _env(scorer, bank_dir, scenes=SCENES[:1])  # bank_size, tau_k, tau_rule: defaults
    _, info = env.reset(seed=0)
    bank = _bank(scorer, bank_dir, info["scene"], 2000)
    assert len(bank) == 2000
    pose = info["start_pose"]
    assert info["tau"] == pytest.approx(_knn_tau(bank, pose, 100), abs=1e-12)
    assert abs(_knn_tau(bank, pose, 100) - _knn_tau(bank, pose, 20)) > 1e-6  # the check tells K apart
    env.close()


@pytest.mark.slow
def test_agent_config_defaults_reach_the_vector_env(scorer, bank_dir):
    """AgentConfig's default bank size and action cap reach ppo.make_env's environments."""
    from autophoto.agents.ppo import AgentConfig, make_env
    from autophoto.env.config import EnvConfig

    cfg = AgentConfig(n_envs=1, n_steps=8, n_minibatches=1, env=EnvConfig(scenes=tuple(SCENES[:1]), size=SIZE))
    vec = make_env(cfg, scorer=scorer, bank_cache=bank_dir)
    vec.reset()
    bank = _bank(scorer, bank_dir, "/".join(map(str, SCENES[0])), 2000)
    for k in range(1, 101):
        _, rews, dones, infos = vec.step(np.array([5]))
        if k == 1:
            assert infos[0]["tau"] == pytest.approx(_knn_tau(bank, infos[0]["start_pose"], 100), abs=1e-12)
        assert bool(dones[0]) == (k == 100), k
    assert infos[0]["TimeLimit.truncated"] and rews[0] == -1.0
    vec.close()


@pytest.mark.slow
def test_default_cap_of_100_actions(scorer, bank_dir):
    tr = _env(scorer, bank_dir, scenes=SCENES[:1], bank_size=60)
    tr.reset(seed=0)
    outs = [tr.step(5) for _ in range(100)]  # left10: a turn never collides
    assert [o[3] for o in outs] == [False] * 99 + [True] and outs[-1][1] == -1.0
    ev = _env(scorer, bank_dir, scenes=SCENES[:1], bank_size=60, mode="eval")
    ev.reset(seed=0)
    outs = [ev.step(5) for _ in range(100)]
    assert [o[2] for o in outs] == [False] * 99 + [True]
    assert outs[-1][4]["forced_capture"] and outs[-1][4]["steps"] == 100
    tr.close()
    ev.close()


@pytest.mark.slow
def test_default_scene_switch_every_250_episodes(scorer, bank_dir):
    env = _env(scorer, bank_dir, bank_size=60, mode="eval")
    names = [env.reset(seed=0)[1]["scene"]] + [env.reset()[1]["scene"] for _ in range(250)]
    assert len(set(names[:250])) == 1 and names[250] != names[0]
    env.close()


# ------------------------------------------------------------------ capture after moves
def _capture_cases(step, reset, render, scorer, episodes: int = 12, moves: int = 8):
    """Capture after up to ``moves`` random moves, as soon as the current view and the start
    view would give different capture rewards; returns how many episodes told them apart."""
    rng = np.random.default_rng(0)
    told_apart = 0
    for ep in range(episodes):
        info = reset(ep)
        start_wins = info["start_score"] > info["tau"]
        for _ in range(moves):
            _, _, done, info = step(int(rng.choice(MOVES)))
            assert not done
            if (info["score"] > info["tau"]) != start_wins:
                break
        now = render()
        assert scorer.score([now])[0] == pytest.approx(info["score"], abs=1e-5)  # info's score is this view's
        told_apart += (info["score"] > info["tau"]) != start_wins
        score, pose = info["score"], info["pose"]
        _, r, done, info = step(C.CAPTURE_ACTION)
        assert done and r == (1.0 if score > info["tau"] else -1.0)
        assert info["final_score"] == score and info["final_pose"] == pose
        assert info["success"] == (score > info["tau"])
    return told_apart


@pytest.mark.slow
def test_capture_is_judged_on_the_current_view_after_moves(scorer, bank_dir):
    env = _env(scorer, bank_dir, scenes=SCENES[:1], bank_size=60)

    def step(a):
        o, r, term, trunc, info = env.step(a)
        return o, r, term or trunc, info

    told_apart = _capture_cases(step, lambda s: env.reset(seed=s)[1], env.render, scorer)
    assert told_apart >= 2
    env.close()


@pytest.mark.slow
def test_batched_capture_is_judged_on_the_current_view_after_moves(scorer, bank_dir):
    from autophoto.env.vector import BatchedAutoPhotoVecEnv

    vec = BatchedAutoPhotoVecEnv(1, scorer=scorer, scenes=SCENES[:1], bank_size=60, bank_cache=bank_dir, size=SIZE)
    last = {}

    def reset(s):
        vec.seed(s)
        vec.reset()
        _, _, _, infos = vec.step(np.array([5]))  # the vector env's reset gives no info: one turn
        last["info"] = infos[0]
        return infos[0]

    def step(a):
        o, r, d, infos = vec.step(np.array([a]))
        return o, float(r[0]), bool(d[0]), infos[0]

    told_apart = _capture_cases(step, reset, lambda: vec.render()[0], scorer)
    assert told_apart >= 2
    vec.close()


# ------------------------------------------------------------------ exploration: the shared zeta
@pytest.mark.slow
def test_exploration_bonus_counts_the_shared_zeta_not_the_episode_step(scorer, bank_dir):
    zeta = Counter()
    a, b = _env(scorer, bank_dir, bank_size=60, zeta=zeta), _env(scorer, bank_dir, bank_size=60, zeta=zeta)
    a.reset(seed=0)
    _, info = b.reset(seed=1)  # (a seeded reset restarts zeta at 0)
    zeta.value = 5000
    for _ in range(3):
        a.step(5)
    # b's first move: t = 0, zeta = 5003
    _, r, _, _, info2 = b.step(6)
    expected = info2["score"] - info["score"] + 0.1 * 0.9999**5003
    assert r == pytest.approx(expected, abs=1e-9) and zeta.value == 5004
    assert abs(0.1 * 0.9999**5003 - 0.1) > 0.03  # the bonus at zeta is far from the bonus at t
    _, r3, _, _, info3 = b.step(5)  # second move: t = 1
    assert r3 == pytest.approx(info3["score"] - info2["score"] + 0.1 * 0.9999**5004 - 0.005, abs=1e-9)
    a.close()
    b.close()


@pytest.mark.slow
def test_batched_exploration_bonus_counts_the_shared_zeta(scorer, bank_dir):
    from autophoto.env.vector import BatchedAutoPhotoVecEnv

    zeta = Counter()
    vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, zeta=zeta, scenes=SCENES, bank_size=60, bank_cache=bank_dir,
                                 size=SIZE)
    vec.seed(0)
    vec.reset()  # (a seeded reset restarts zeta at 0)
    zeta.value = 4000
    _, _, _, i0 = vec.step(np.array([5, 6]))
    _, r, _, i1 = vec.step(np.array([6, 5]))
    # env 0 moves at zeta 4002, env 1 at 4003 (environment order); both at t = 1
    for j, z in ((0, 4002), (1, 4003)):
        assert r[j] == pytest.approx(i1[j]["score"] - i0[j]["score"] + 0.1 * 0.9999**z - 0.005, abs=1e-6)
    assert zeta.value == 4004
    vec.close()


# ------------------------------------------------------------------ start re-sampling
@pytest.mark.slow
def test_training_resamples_low_starts_and_evaluation_never_does(scorer, bank_dir):
    """Same seed, same first draw: a start at or above scene mean - std is kept by both modes;
    a start below it is kept in evaluation and re-drawn in training."""
    one = SCENES[:1]  # one scene: seeded resets never reload
    tr, ev = _env(scorer, bank_dir, scenes=one, bank_size=60), _env(scorer, bank_dir, scenes=one, bank_size=60,
                                                                    mode="eval")
    bank = _bank(scorer, bank_dir, "apartments/1000", 60)
    low = bank.scene_mean - bank.scene_std
    low_kept_in_eval = kept_by_both = 0
    for s in range(30):
        _, ie = ev.reset(seed=s)
        _, it = tr.reset(seed=s)
        assert it["scene"] == ie["scene"] and it["start_score"] >= low, s
        if ie["start_score"] < low:
            low_kept_in_eval += 1
            assert it["start_pose"] != ie["start_pose"]
        else:
            kept_by_both += 1
            assert it["start_pose"] == ie["start_pose"] and it["start_score"] == ie["start_score"]
    assert low_kept_in_eval >= 2 and kept_by_both >= 15, (low_kept_in_eval, kept_by_both)
    tr.close()
    ev.close()


def test_reset_pose_option_is_never_resampled(scorer, bank_dir):
    env = _env(scorer, bank_dir, bank_size=60)
    bank = _bank(scorer, bank_dir, "apartments/1000", 60)
    worst = Pose(*bank.poses[int(np.argmin(bank.scores))])
    _, info = env.reset(seed=0, options={"scene": SCENES[0], "pose": worst})
    assert info["start_pose"] == worst and info["start_score"] < bank.scene_mean - bank.scene_std
    env.close()


# ------------------------------------------------------------------ the robustness losses
def test_robustness_losses_score_s_against_its_own_crop_and_exposure():
    import torch

    from autophoto.aesthetics.losses import aesthetic_loss_step
    from autophoto.aesthetics.model import preprocess

    torch.manual_seed(0)
    model = make_model(ModelPreset("tiny", 8, 32)).eval()  # eval: one pass equals separate passes
    rng = np.random.default_rng(0)
    imgs1 = [rng.integers(0, 256, (32, 32, 3), dtype=np.uint8) for _ in range(6)]
    imgs2 = [rng.integers(0, 256, (32, 32, 3), dtype=np.uint8) for _ in range(6)]
    total, parts, rb = aesthetic_loss_step(model, imgs1, imgs2, np.random.default_rng(3))
    assert 0 < rb.which.sum() < 6  # both s1 and s2 are chosen somewhere
    for i, k in enumerate(rb.which):
        assert rb.s[i] is (imgs1[i] if k == 0 else imgs2[i])

    def phi(images):
        with torch.no_grad():
            return model(preprocess(list(images), model.preset, device="cpu")).double()

    phi1, phi2, phi_s, phi_c, phi_p = phi(imgs1), phi(imgs2), phi(rb.s), phi(rb.s_crop), phi(rb.s_poor)
    rank = torch.clamp(phi2 - phi1 + 1, min=0).mean()
    sim = (0.5 * (phi_s - phi_c) ** 2).mean()
    expo = torch.clamp(phi_p - phi_s + 1, min=0).mean()
    assert parts["rank"] == pytest.approx(float(rank), abs=1e-5)
    assert parts["sim"] == pytest.approx(float(sim), abs=1e-5)
    assert parts["expo"] == pytest.approx(float(expo), abs=1e-5)
    assert parts["total"] == pytest.approx(0.6 * float(rank) + 0.4 * (0.875 * float(sim) + 0.125 * float(expo)),
                                           abs=1e-5)


# ------------------------------------------------------------------ PPO: the built model
def test_ppo_hyperparameters_and_activations_reach_the_built_model(scorer, bank_dir):
    from torch import nn

    from autophoto.agents import ppo
    from autophoto.env.config import EnvConfig

    base = dict(preset="test", total_steps=64, n_envs=2, n_steps=16, n_minibatches=2, n_epochs=1,
                env=EnvConfig(scenes=tuple(SCENES), bank_size=60, size=SIZE, max_actions=12))
    env = ppo.make_env(ppo.AgentConfig(**base), scorer=scorer, bank_cache=bank_dir)
    model = ppo.make_model(ppo.AgentConfig(**base), env, device="cpu")
    from sb3_contrib import RecurrentPPO

    assert isinstance(model, RecurrentPPO)
    assert (model.gamma, model.ent_coef, model.gae_lambda, model.vf_coef, model.max_grad_norm) == (
        0.99, 0.01, 0.95, 0.5, 0.5)
    assert model.clip_range(1.0) == 0.2 and model.learning_rate == 2.5e-4
    other = ppo.make_model(ppo.AgentConfig(**base, gamma=0.97, ent_coef=0.03), env, device="cpu")
    assert (other.gamma, other.ent_coef) == (0.97, 0.03)
    pol = model.policy
    acts = [type(m) for m in pol.features_extractor.net if not isinstance(m, nn.Linear)]
    assert acts == [nn.Tanh]
    for net in (pol.mlp_extractor.policy_net, pol.mlp_extractor.value_net):
        layers = [type(m) for m in net]
        assert layers == [nn.Linear, nn.Tanh] * 3, layers
    env.close()
