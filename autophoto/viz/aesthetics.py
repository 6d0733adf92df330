"""Figures of the aesthetic model (notebook 01): Table I as bars, score stability under small
shifts with and without blur pooling, the model's scores against the rater's."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import InputError
from .figures import pyplot

#: Table I's accuracy rows drawn as bars (key, short label); the MSE rows go in their own panel
ACCURACY_ROWS = (("cpc_crop_ranking", "crop ranking"), ("ava_cross_view", "cross-view"),
                 ("exposure", "exposure"), ("furnished_small_margin_acc", "furnished pairs"))
ERROR_ROWS = (("min_crop_mse_z", "minimal-crop MSE (z)"),)
RAW_ERROR_ROWS = (("min_crop_mse", "minimal-crop MSE"),)
CORRELATION_ROWS = (("spearman", "Spearman"), ("furnished_spearman", "furnished Spearman"))
_COLORS = ("#7f7f7f", "#4f81bd", "#c0504d", "#9bbb59", "#8064a2", "#f79646", "#4bacc6")


def table1_bars(table: Mapping[str, Mapping], title: str | None = "Table I on held-out views", axes=None,
                error_rows: Sequence[tuple[str, str]] = ERROR_ROWS):
    """Table I (``{model: metrics}``, what :func:`autophoto.aesthetics.recipe.evaluate_weights`
    returns) as grouped bars: accuracies (%), correlations with the rater, and the minimal-crop
    error (lower is better; ``error_rows`` picks which, e.g. :data:`RAW_ERROR_ROWS`). Draws into
    ``axes`` (three axes, e.g. one row of a bigger figure) or a new figure; returns the figure."""
    plt = pyplot()
    names = list(table)
    if not names:
        raise InputError("an empty Table I: give {model name: metrics}")
    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), gridspec_kw={"width_ratios": [4, 2, 1.2]})
        own = True
    else:
        if len(axes) != 3:
            raise InputError(f"table1_bars draws three panels; got {len(axes)} axes")
        fig, own = axes[0].figure, False
    for ax, rows, scale, ylabel in ((axes[0], ACCURACY_ROWS, 100.0, "accuracy (%)"),
                                    (axes[1], CORRELATION_ROWS, 1.0, "Spearman rho"),
                                    (axes[2], tuple(error_rows), 1.0, "MSE (lower is better)")):
        x = np.arange(len(rows))
        w = 0.8 / len(names)
        for k, n in enumerate(names):
            vals = [scale * float(table[n].get(key, np.nan)) for key, _ in rows]
            ax.bar(x + (k - (len(names) - 1) / 2) * w, vals, w, label=n, color=_COLORS[k % len(_COLORS)])
        ax.set_xticks(x, [lab for _, lab in rows], fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        lo = np.nanmin([scale * float(table[n].get(key, np.nan)) for n in names for key, _ in rows] + [np.inf])
        if ax is axes[0] and np.isfinite(lo) and lo > 50:
            ax.set_ylim(40, 100)  # differences of a few points stay visible above chance (50 %)
        elif ax is axes[1] and np.isfinite(lo) and lo > 0.3:
            ax.set_ylim(lo - 0.2, 1.0)
        ax.tick_params(axis="y", labelsize=8)
    axes[0].axhline(50, color="k", lw=0.6, ls=":")  # chance for a pair
    axes[0].legend(fontsize=7, loc="lower right")
    if title:
        (fig.suptitle if own else axes[0].set_title)(title, fontsize=10, **({} if own else {"loc": "left"}))
    if own:
        fig.tight_layout()
    return fig


def loss_ablation_bars(res: Mapping, splits: Sequence[str] | None = None):
    """The aesthetics loss ablation (:func:`autophoto.aesthetics.loss_ablation.loss_ablation`'s
    results, or the shipped ones) as Table I bars, one row of panels per held-out split (default:
    every split of its config), the raw minimal-crop MSE in the error panel (the row the similarity
    term moves). Returns the figure."""
    from ..aesthetics.loss_ablation import loss_ablation_table

    plt = pyplot()
    splits = list(splits or res.get("config", {}).get("splits", ()))
    if not splits:
        raise InputError("no held-out split to draw: give splits=[...] (e.g. 'val', 'test', 'lofts')")
    fig, axes = plt.subplots(len(splits), 3, figsize=(11, 3.0 * len(splits)),
                             gridspec_kw={"width_ratios": [4, 2, 1.2]}, squeeze=False)
    for row, sp in zip(axes, splits):
        table1_bars(loss_ablation_table(res, sp), title=f"Table I on {sp}", axes=row, error_rows=RAW_ERROR_ROWS)
    budget = res.get("config", {}).get("iterations")
    fig.suptitle("the aesthetics loss ablation" + (f": every variant from scratch, {budget} iterations"
                                                   if budget else ""), fontsize=10)
    fig.tight_layout()
    return fig


def shift_stability(curves: Mapping[str, Sequence[float]], ax=None, title: str | None = None):
    """Mean |score change| against the sideways shift (px) of the frame, one line per
    ``{label: values}`` (from :func:`autophoto.aesthetics.evaluate.shift_sensitivity`)."""
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3))
    for k, (label, vals) in enumerate(curves.items()):
        v = np.asarray(vals, dtype=float)
        ax.plot(np.arange(len(v)), v, "o-", label=label, color=_COLORS[(k + 1) % len(_COLORS)])
    ax.set_xlabel("shift of the frame (px)")
    ax.set_ylabel("mean |score change|")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return ax.figure


def score_scatter(rater_scores, model_scores, ax=None, title: str | None = None):
    """The model's score against the rater's noiseless score, one point a view, with the
    Spearman correlation in the title."""
    from scipy.stats import spearmanr

    plt = pyplot()
    x, y = np.asarray(rater_scores, dtype=float), np.asarray(model_scores, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or len(x) < 3:
        raise InputError(f"give two equal-length lists of at least 3 scores, got {x.shape} and {y.shape}")
    if ax is None:
        _, ax = plt.subplots(figsize=(4, 4))
    ax.scatter(x, y, s=14, alpha=0.7, color=_COLORS[1])
    rho = spearmanr(x, y).statistic
    ax.set_xlabel("rater score (noiseless)")
    ax.set_ylabel("model score")
    ax.set_title(f"{title + ': ' if title else ''}Spearman {rho:.2f} over {len(x)} views", fontsize=10)
    return ax.figure


__all__ = ["table1_bars", "loss_ablation_bars", "shift_stability", "score_scatter"]
