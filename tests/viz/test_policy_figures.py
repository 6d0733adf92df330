"""Notebook 04's pictures: the action shares of many steps, and the policy's probabilities and
value along an episode."""

from __future__ import annotations

import numpy as np
import pytest

from autophoto.viz.evaluation import action_histogram, policy_trace_figure


def test_action_histogram_shows_each_actions_share():
    fig = action_histogram([2, 2, 2, 6, 4, 3, 3, 2])
    ax = fig.axes[0]
    heights = [p.get_height() for p in ax.patches]
    assert len(heights) == 9 and sum(heights) == pytest.approx(100.0)
    names = [t.get_text() for t in ax.get_xticklabels()]
    assert heights[names.index("right30")] == pytest.approx(50.0)
    assert heights[names.index("capture")] == pytest.approx(25.0)
    with pytest.raises(ValueError, match="in 0..8"):
        action_histogram([0, 9])
    with pytest.raises(ValueError, match="no actions"):
        action_histogram([])


def test_policy_trace_figure_draws_probabilities_score_and_value():
    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(9), size=5)
    tr = {"probs": p, "score": rng.normal(size=5), "value": rng.normal(size=5)}
    fig = policy_trace_figure(tr, actions=p.argmax(1), title="x")
    heat, lines = fig.axes[0], fig.axes[1]
    assert np.allclose(heat.images[0].get_array(), p.T)
    assert len(lines.lines) == 2
    assert np.allclose(lines.lines[1].get_ydata(), tr["value"])
