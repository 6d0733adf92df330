"""Agreement metrics (Spearman, small-margin pairs) and :func:`calibration_report`: how the rater's
scores are spread and how much of them the pixel baseline explains."""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from .baseline import PixelBaseline, pixel_statistics
from .panel import Rater
from .terms import TERM_NAMES


def spearman(a, b) -> float:
    """Spearman rank correlation (average ranks for ties)."""
    from scipy.stats import spearmanr

    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(a) < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    return float(spearmanr(a, b).statistic)


def small_margin_pairs(scores, groups, lo: float = 0.3, hi: float = 1.0, mask=None, max_pairs: int | None = None,
                       rng: np.random.Generator | None = None) -> np.ndarray:
    """Index pairs (i, j), i < j, within the same group, ``lo <= |s_i - s_j| <= hi`` (optionally
    restricted to ``mask``; subsampled to ``max_pairs`` with ``rng``). Shape (n_pairs, 2)."""
    s, g = np.asarray(scores, dtype=np.float64), np.asarray(groups)
    keep = np.ones(len(s), bool) if mask is None else np.asarray(mask, bool)
    out = []
    for grp in np.unique(g[keep]):
        idx = np.flatnonzero(keep & (g == grp))
        if len(idx) < 2:
            continue
        i, j = np.triu_indices(len(idx), 1)
        d = np.abs(s[idx[i]] - s[idx[j]])
        sel = (d >= lo) & (d <= hi)
        out.append(np.stack([idx[i[sel]], idx[j[sel]]], axis=1))
    pairs = np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)
    if max_pairs is not None and len(pairs) > max_pairs:
        rng = rng if rng is not None else np.random.default_rng(0)
        pairs = pairs[np.sort(rng.choice(len(pairs), max_pairs, replace=False))]
    return pairs


def pair_accuracy(pred, scores, pairs) -> float:
    """Share of pairs whose predicted order matches the score order (a predicted tie counts 0.5)."""
    pairs = np.asarray(pairs)
    if len(pairs) == 0:
        return float("nan")
    p, s = np.asarray(pred, dtype=np.float64), np.asarray(scores, dtype=np.float64)
    dp = np.sign(p[pairs[:, 0]] - p[pairs[:, 1]])
    ds = np.sign(s[pairs[:, 0]] - s[pairs[:, 1]])
    return float(np.mean(np.where(dp == 0, 0.5, dp == ds)))



# ------------------------------------------------------------------------------ calibration
FURNISHED_SHARE = 0.15  # views with at least this furniture share are "furnished"
BARE_WALL_SHARE = 0.01  # views with less are "bare walls"


def _resolve_scenes(scenes):
    from ...world import make_scene, split_seeds

    if isinstance(scenes, str):
        fam, seeds = split_seeds(scenes)
        return [make_scene(fam, s) for s in seeds]
    out = []
    for s in scenes:
        if hasattr(s, "compile"):
            out.append(s)
        else:
            fam, seed = s
            out.append(make_scene(fam, int(seed)))
    if not out:
        raise InputError("calibration needs at least one scene")
    return out


def sample_views(scenes, n_views: int, size: int = 128, seed: int = 0, progress: bool = False):
    """``n_views`` random navigable views spread evenly over ``scenes`` (Scenes, (family,
    seed) pairs or a split name). Yields ``(scene_index, scene, pose, View)``."""
    from ..._progress import tqdm
    from ...world.navigation import Navigator
    from ...world.render import Renderer

    scenes = _resolve_scenes(scenes)
    counts = [n_views // len(scenes) + (1 if k < n_views % len(scenes) else 0) for k in range(len(scenes))]
    bar = tqdm(total=n_views, desc="views", disable=not progress)
    for k, (scene, c) in enumerate(zip(scenes, counts)):
        if c == 0:
            continue
        nav = Navigator(scene)
        rng = np.random.default_rng([seed, k, scene.seed])
        with Renderer(scene, size, size) as r:
            for _ in range(c):
                pose = nav.sample_pose(rng)
                yield k, scene, pose, r.render(pose)
                bar.update(1)
    bar.close()


def calibration_report(scenes, n_views: int = 1500, size: int = 128, seed: int = 0, rater: Rater | None = None,
                       progress: bool = False, keep_views: bool = False) -> dict:
    """Score distribution of random views and how much a pixel-statistics baseline explains.

    The :class:`PixelBaseline` is fitted on a random half of the views and tested on the
    other half: Spearman overall and on furnished views (furniture share >= 0.15), and the
    pair accuracy on within-scene pairs of furnished test views whose rater scores differ by
    0.3-1.0. With ``keep_views`` the report also holds ``"views"`` (the View objects).
    """
    rater = rater if rater is not None else Rater()
    rows, feats, views = [], [], []
    for k, scene, pose, view in sample_views(scenes, n_views, size, seed, progress):
        t = rater.terms(view)
        rows.append({"scene": scene.name, "scene_index": k, "pose": pose.to_dict(), "score": rater.score_from_terms(t),
                     **t})
        feats.append(pixel_statistics(view.rgb))
        if keep_views:
            views.append(view)
    s = np.array([r["score"] for r in rows])
    fs = np.array([r["subject_share"] for r in rows])
    g = np.array([r["scene_index"] for r in rows])
    x = np.stack(feats)
    furnished, bare = fs >= FURNISHED_SHARE, fs < BARE_WALL_SHARE
    per_scene = {}
    for k in np.unique(g):
        m = g == k
        per_scene[rows[int(np.flatnonzero(m)[0])]["scene"]] = {"n": int(m.sum()), "mean": float(s[m].mean()),
                                                              "std": float(s[m].std())}
    rng = np.random.default_rng([seed, 99])
    perm = rng.permutation(len(s))
    train, test = np.zeros(len(s), bool), np.zeros(len(s), bool)
    train[perm[: len(s) // 2]] = True
    test[perm[len(s) // 2:]] = True
    base = PixelBaseline().fit(x[train], s[train])
    pred = np.full(len(s), np.nan)
    pred[test] = base.predict(x[test])
    pairs = small_margin_pairs(s, g, 0.3, 1.0, mask=test & furnished)
    pairs_all = small_margin_pairs(s, g, 0.3, 1.0, mask=test)
    ft = test & furnished
    term_stats = {}
    for name in TERM_NAMES:
        tv = np.array([r[name] for r in rows])
        term_stats[name] = {"mean": float(tv.mean()), "std": float(tv.std()),
                            "spearman_with_score": spearman(tv, s),
                            "spearman_with_score_furnished": spearman(tv[furnished], s[furnished])}
    rep = {
        "rater_hash": rater.hash,
        "n_views": len(s),
        "size": size,
        "scores": {"mean": float(s.mean()), "std": float(s.std()), "min": float(s.min()), "max": float(s.max()),
                   "percentiles": {str(p): float(np.percentile(s, p)) for p in (1, 5, 10, 25, 50, 75, 90, 95, 99)}},
        "per_scene": per_scene,
        "scene_std_mean": float(np.mean([v["std"] for v in per_scene.values()])),
        # share of a scene's views above its mean + std (the paper's tau; Gibson: ~13 % beat
        # the local tau) and the skewness of the scores (0 = symmetric; < 0: a tail of bad views)
        "above_scene_mean_plus_std": float(np.mean([np.mean(s[g == k] > s[g == k].mean() + s[g == k].std())
                                                    for k in np.unique(g)])),
        "skewness": float(((s - s.mean()) ** 3).mean() / max(s.std(), 1e-12) ** 3),
        "scene_mean_range": [float(min(v["mean"] for v in per_scene.values())),
                             float(max(v["mean"] for v in per_scene.values()))],
        "bare_wall_share": float(bare.mean()),
        "bare_wall_score": float(s[bare].mean()) if bare.any() else float("nan"),
        "furnished_share": float(furnished.mean()),
        "furnished_score": {"mean": float(s[furnished].mean()), "std": float(s[furnished].std())}
        if furnished.any() else {},
        "terms": term_stats,
        "pixel_baseline": {
            "alpha": base.alpha,
            "spearman_all": spearman(pred[test], s[test]),
            "spearman_furnished": spearman(pred[ft], s[ft]),
            "n_test": int(test.sum()), "n_test_furnished": int(ft.sum()),
            "pair_accuracy_furnished_small_margin": pair_accuracy(pred, s, pairs), "n_pairs_furnished": len(pairs),
            "pair_accuracy_all_small_margin": pair_accuracy(pred, s, pairs_all), "n_pairs_all": len(pairs_all),
        },
        "records": rows,
    }
    if keep_views:
        rep["views"] = views
    return rep
