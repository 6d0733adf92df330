"""Notebook 03's reward pictures: an episode's terms recomputed under any RewardConfig, and the
stacked bars of them."""

from __future__ import annotations

from itertools import accumulate

import pytest

from autophoto.env.rewards import RewardConfig
from autophoto.viz.rewards import reward_bars

TRACE = [{"action": 1, "phi_prev": 0.2, "phi": 0.5, "zeta": 10, "t": 0},
         {"action": 0, "phi_prev": 0.5, "phi": 0.4, "zeta": 11, "t": 1},
         {"action": 5, "phi_prev": 0.4, "phi": 0.9, "zeta": 12, "t": 2},
         {"action": 3, "phi_prev": 0.9, "phi": 0.9, "zeta": 13, "t": 3}]


def test_episode_terms_are_the_env_formula_and_telescope():
    cfg = RewardConfig()
    terms = cfg.episode_terms(TRACE, tau=0.6)
    assert terms[-1] == {"capture": 1.0}
    for s, t in zip(TRACE[:-1], terms[:-1]):
        assert t == cfg.move_terms(s["phi_prev"], s["phi"], s["zeta"], s["t"])
    assert sum(t["score_diff"] for t in terms[:-1]) == pytest.approx(0.9 - 0.2)  # phi(s_T) - phi(s_0)
    assert sum(t["time_penalty"] for t in terms[:-1]) == pytest.approx(-0.0025 * 3 * 2)
    assert cfg.episode_terms(TRACE, tau=0.95)[-1] == {"capture": -1.0}
    off = RewardConfig(score_diff=False, time_penalty=False).episode_terms(TRACE, tau=0.6)
    assert all(t["score_diff"] == 0 and t["time_penalty"] == 0 and t["exploration"] > 0 for t in off[:-1])


def test_reward_bars_stack_each_term_and_draw_the_return():
    terms = RewardConfig().episode_terms(TRACE, tau=0.6)
    fig = reward_bars(terms, step_labels=["l30", "fwd", "l10", "cap"])
    ax = fig.axes[0]
    (line,) = [ln for ln in ax.lines if ln.get_label() == "return so far"]
    assert list(line.get_ydata()) == pytest.approx(list(accumulate(sum(t.values()) for t in terms)))
    assert [t.get_text() for t in ax.get_xticklabels()] == ["l30", "fwd", "l10", "cap"]
    labels = {t.get_text() for t in ax.get_legend().get_texts()}
    assert {"score difference", "exploration bonus", "time penalty", "capture (+1 / -1)", "return so far"} <= labels
    # the negative score difference of step 2 hangs below zero
    assert min(p.get_y() + min(p.get_height(), 0) for p in ax.patches) < -0.09
    with pytest.raises(ValueError, match="no steps"):
        reward_bars([])
