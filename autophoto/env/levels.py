"""Score levels: how well a scorer rates each home, and the local threshold tau it implies.

The agent can fail where every view scores low (tau below zero in night-lit
lofts of concrete and black steel). :func:`score_levels` measures, per scene, the mean and
spread of the bank scores and the mean tau over the bank's own positions, with the scene's
mood and palette, so splits, families and moods can be compared:

    rows = score_levels([("apartments", s) for s in range(8)], scorer, n=500)
    summarise_levels(rows, by="mood")

A bank of ``n`` views with tau from the ``k = round(K n / N)`` nearest views keeps the
paper's local region (K = 100 of N = 2000, Sec. 6.2) the same share of the home; pass
``n = 2000`` for the paper's own banks.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np

from ..constants import TAU_K, VIEW_BANK_SIZE
from .threshold import build_bank, threshold

N_STARTS = 100  # bank positions tau is averaged over


def region_k(n: int) -> int:
    """The K of a bank of ``n`` views that covers the share of the home the paper's K = 100 of
    N = 2000 does."""
    return max(2, int(round(TAU_K * n / VIEW_BANK_SIZE)))


def score_levels(scene_keys: Sequence, scorer, n: int = 500, cache_dir=None,
                 progress: bool = True, size: int = 128) -> list[dict]:
    """One row per ``(family, seed)``: mood, palette, sparse, bank mean and std, the mean
    and the 10th percentile of tau over :data:`N_STARTS` bank positions (KNN rule, k from
    :func:`region_k`), and the share of tau below zero."""
    from .._progress import tqdm
    from ..world.scenes import make_scene

    k = region_k(n)
    rows = []
    for family, seed in tqdm(list(scene_keys), desc="score levels", disable=not progress):
        scene = make_scene(family, int(seed))
        bank = build_bank(scene, scorer.score, scorer.hash, n=n, cache_dir=cache_dir, progress=False, size=size)
        idx = np.linspace(0, len(bank) - 1, min(N_STARTS, len(bank))).round().astype(int)
        taus = np.array([threshold(bank, bank.poses[i], "knn", k) for i in idx])
        rows.append({"scene": scene.name, "family": family, "seed": int(seed),
                     "mood": scene.mood, "palette": scene.palette, "sparse": bool(scene.sparse),
                     "mean": float(bank.scores.mean()), "std": float(bank.scores.std()),
                     "tau": float(taus.mean()), "tau_p10": float(np.percentile(taus, 10)),
                     "tau_below_zero": float((taus < 0).mean()), "n": int(n), "k": k})
    return rows


def summarise_levels(rows: Sequence[dict], by: str | tuple = "family") -> list[dict]:
    """Rows grouped by ``by`` (a row key or a tuple of keys): scenes, mean of the scene means,
    mean tau with its standard error, the lowest scene tau, and scenes with mean tau < 0."""
    keys = (by,) if isinstance(by, str) else tuple(by)
    groups = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in keys)].append(r)
    out = []
    for g, rs in sorted(groups.items(), key=lambda kv: tuple(str(v) for v in kv[0])):
        tau = np.array([r["tau"] for r in rs])
        out.append({**dict(zip(keys, g)), "scenes": len(rs), "mean": float(np.mean([r["mean"] for r in rs])),
                    "tau": float(tau.mean()), "tau_se": float(tau.std(ddof=1) / np.sqrt(len(tau))) if len(tau) > 1
                    else 0.0, "tau_min": float(tau.min()), "tau_below_zero": int((tau < 0).sum())})
    return out


def format_levels(summary: Sequence[dict]) -> str:
    """A markdown table of :func:`summarise_levels` rows."""
    if not summary:
        return ""
    keys = [k for k in summary[0] if k not in ("scenes", "mean", "tau", "tau_se", "tau_min", "tau_below_zero")]
    head = "| " + " | ".join(keys) + " | scenes | mean score | mean tau | lowest tau | scenes with tau < 0 |"
    lines = [head, "|" + "---|" * (len(keys) + 5)]
    for r in summary:
        lines.append("| " + " | ".join(str(r[k]) for k in keys)
                     + f" | {r['scenes']} | {r['mean']:.2f} | {r['tau']:.2f} ± {r['tau_se']:.2f} | {r['tau_min']:.2f}"
                     f" | {r['tau_below_zero']} |")
    return "\n".join(lines)


__all__ = ["score_levels", "summarise_levels", "format_levels", "region_k", "N_STARTS"]
