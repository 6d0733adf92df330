"""GAE written out (autophoto.agents.advantages) agrees with a hand computation and with SB3's
own rollout buffer; the clipped surrogate is flat past the clip range."""

from __future__ import annotations

import numpy as np
import pytest

from autophoto.agents.advantages import clipped_surrogate, gae, sb3_gae, td_errors, update_diagnostics


def test_gae_by_hand_on_three_steps():
    r, v = [1.0, 0.0, 2.0], [0.5, 1.0, 0.0]
    # delta = r + 0.5 V(next) (1 - done) - V: 1 + 0.5 - 0.5, 0 + 0 - 1, 2 - 0 (terminal)
    assert td_errors(r, v, gamma=0.5).tolist() == [1.0, -1.0, 2.0]
    adv, ret = gae(r, v, gamma=0.5, lam=0.5)
    assert adv.tolist() == [0.875, -0.5, 2.0]  # A1 = -1 + 0.25 * 2, A0 = 1 + 0.25 * -0.5
    assert ret.tolist() == [1.375, 0.5, 2.0]
    # an episode starting at step 2: nothing is bootstrapped or carried across it
    adv, _ = gae(r, v, episode_starts=[True, False, True], gamma=0.5, lam=0.5)
    assert adv.tolist() == [0.75, -1.0, 2.0]
    # not terminal: the last step bootstraps from the value after it
    assert td_errors(r, v, last_value=4.0, last_done=False, gamma=0.5)[-1] == 4.0


def test_with_lambda_and_gamma_one_the_advantage_telescopes_to_the_return_less_the_value():
    rng = np.random.default_rng(0)
    r, v = rng.normal(size=12), rng.normal(size=12)
    adv, ret = gae(r, v, gamma=1.0, lam=1.0)
    assert adv[0] == pytest.approx(r.sum() - v[0])
    assert ret == pytest.approx(np.cumsum(r[::-1])[::-1])


@pytest.mark.parametrize("last_done", [True, False])
def test_gae_matches_sb3s_rollout_buffer(last_done):
    rng = np.random.default_rng(1)
    n = 64
    r, v = rng.normal(size=n), rng.normal(size=n)
    starts = rng.random(n) < 0.1
    starts[0] = True
    ours = gae(r, v, last_value=0.7, episode_starts=starts, last_done=last_done, gamma=0.99, lam=0.95)
    theirs = sb3_gae(r, v, last_value=0.7, episode_starts=starts, last_done=last_done, gamma=0.99, lam=0.95)
    np.testing.assert_allclose(ours[0], theirs[0], atol=1e-5)
    np.testing.assert_allclose(ours[1], theirs[1], atol=1e-5)
    assert not np.allclose(ours[0], gae(r, v, 0.7, starts, last_done, 0.99, 0.9)[0], atol=1e-3)  # lam matters


def test_clipped_surrogate_is_flat_past_the_clip_range():
    rho = np.array([0.5, 0.8, 1.0, 1.1, 1.2, 1.5, 3.0])
    assert clipped_surrogate(rho, 2.0, 0.2).tolist() == pytest.approx([1.0, 1.6, 2.0, 2.2, 2.4, 2.4, 2.4])
    assert clipped_surrogate(rho, -1.0, 0.2).tolist() == pytest.approx([-0.8, -0.8, -1.0, -1.1, -1.2, -1.5, -3.0])


def test_bad_rollouts_are_refused():
    with pytest.raises(ValueError, match="one entry per step"):
        gae([1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match="finite"):
        td_errors([np.nan], [0.0])
    with pytest.raises(ValueError, match="episode_starts"):
        gae([1.0, 2.0], [0.0, 0.0], episode_starts=[True])


def test_update_diagnostics_averages_what_sb3_logged():
    rows = [{"steps": 64, "ep_reward": 1.0},  # the first iteration logs no update
            {"steps": 128, "approx_kl": 0.01, "clip_fraction": 0.1, "entropy_loss": -2.0},
            {"steps": 192, "approx_kl": 0.03, "clip_fraction": 0.3, "entropy_loss": -1.0}]
    d = update_diagnostics(rows)
    assert d["iterations"] == 2 and d["approx_kl"] == pytest.approx(0.02)
    assert d["clip_fraction"] == pytest.approx(0.2) and d["entropy"] == pytest.approx(1.5)
    assert "policy_loss" not in d and update_diagnostics([]) == {"iterations": 0}
