"""Figures of the reward (notebook 03): each step's reward terms as stacked bars, with the
running return, so the shaping, the exploration bonus and the time penalty can be seen adding up."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import InputError
from .figures import pyplot

TERM_COLORS = {"score_diff": "#4f81bd", "exploration": "#9bbb59", "time_penalty": "#c0504d", "capture": "#8064a2"}
TERM_LABELS = {"score_diff": "score difference", "exploration": "exploration bonus", "time_penalty": "time penalty",
               "capture": "capture (+1 / -1)"}


def reward_bars(terms: Sequence[Mapping[str, float]], ax=None, title: str | None = None,
                step_labels: Sequence[str] | None = None):
    """Stacked bars of each step's reward terms (positive terms stacked up from 0, negative ones
    down), and the running return as a line. ``terms``: one dict a step, as
    :meth:`autophoto.env.rewards.RewardConfig.episode_terms` returns. Returns the figure."""
    plt = pyplot()
    if not len(terms):
        raise InputError("no steps to draw")
    if ax is None:
        _, ax = plt.subplots(figsize=(max(5.0, 0.55 * len(terms) + 2), 3.2))
    keys = [k for k in TERM_COLORS if any(k in t for t in terms)]
    keys += sorted({k for t in terms for k in t} - set(keys))
    x = np.arange(len(terms))
    up, down = np.zeros(len(terms)), np.zeros(len(terms))
    for k in keys:
        v = np.array([float(t.get(k, 0.0)) for t in terms])
        pos, neg = np.clip(v, 0, None), np.clip(v, None, 0)
        color = TERM_COLORS.get(k, "#7f7f7f")
        ax.bar(x, pos, 0.7, bottom=up, color=color, label=TERM_LABELS.get(k, k))
        ax.bar(x, neg, 0.7, bottom=down, color=color)
        up, down = up + pos, down + neg
    total = np.cumsum([sum(t.values()) for t in terms])
    ax.plot(x, total, "k.-", lw=1, label="return so far")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xticks(x, list(step_labels) if step_labels is not None else [str(i + 1) for i in x], fontsize=7)
    ax.set_xlabel("step")
    ax.set_ylabel("reward")
    ax.legend(fontsize=7, ncol=2)
    if title:
        ax.set_title(title, fontsize=10)
    return ax.figure


__all__ = ["reward_bars", "TERM_COLORS"]
