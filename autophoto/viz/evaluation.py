"""Figures of the evaluation: Table II as bars, episode lengths, initial vs captured views."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..errors import InputError
from ..evaluation import names as ep
from .figures import filmstrip, pyplot

FAMILY_COLORS = {"apartments": "#4f81bd", "lofts": "#c0504d"}
_OTHER_COLORS = ("#9bbb59", "#8064a2", "#f79646", "#4bacc6", "#7f7f7f")


def _family_color(family: str, k: int) -> str:
    return FAMILY_COLORS.get(family, _OTHER_COLORS[k % len(_OTHER_COLORS)])


def _labels(results: Mapping, names: Sequence[str]) -> list[str]:
    """Axis labels of methods; where two budget rules are in the results, the probing methods
    name theirs ('Greedy (16 moves)', 'Greedy (16 actions)')."""
    cfg = results.get("config", {})
    limit, rules = cfg.get("budget_limit"), cfg.get("budget_rules") or [cfg.get("budget_rule")]
    suffixed = {ep.split_rule(m)[0] for m in names if ep.split_rule(m)[1]}
    out = []
    for m in names:
        base, rule = ep.split_rule(m)
        if rule is None and base in suffixed:
            out.append(f"{ep.method_label(m)} ({limit} {rules[0]})")
        else:
            out.append(ep.method_label(m, limit))
    return out


def table2_bars(results: Mapping, ax=None, paper: bool = True, title: str | None = None):
    """Grouped bars of the success rate (%) per method x family with binomial-SE error bars;
    the paper's Table II numbers (Gibson for apartments, Replica for lofts) as black
    diamonds. Returns the figure."""
    plt = pyplot()
    methods = results["methods"]
    names = sorted(methods, key=ep.method_sort_key)
    fams = sorted({f for m in methods.values() for f in m["families"]}, key=ep.family_sort_key)
    if ax is None:
        _, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(names) + 1.5), 3.6))
    fig = ax.figure
    width = 0.8 / max(len(fams), 1)
    x = np.arange(len(names))
    marked = False
    for k, fam in enumerate(fams):
        off = (k - (len(fams) - 1) / 2) * width
        vals, errs = [], []
        for m in names:
            s = methods[m]["families"].get(fam) or {}
            ok = bool(s.get("n"))
            vals.append(100 * s["success_rate"] if ok else np.nan)
            errs.append(100 * s["success_se"] if ok else 0.0)
        ax.bar(x + off, vals, width * 0.95, yerr=errs, capsize=2, color=_family_color(fam, k),
               label=ep.FAMILY_LABELS.get(fam, fam), error_kw=dict(linewidth=0.8))
        if paper:
            ref = [ep.PAPER_TABLE_II["success_pct"].get(ep.canonical_method(m), {}).get(fam) for m in names]
            px = [xi + off for xi, r in zip(x, ref) if r is not None]
            py = [r[0] for r in ref if r is not None]
            if px:
                ax.plot(px, py, "D", color="black", markersize=4, zorder=5,
                        label=None if marked else "paper (Gibson / Replica)")
                marked = True
    ax.set_xticks(x)
    ax.set_xticklabels(_labels(results, names), rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("success  phi(s_T) > tau  (%)", fontsize=8)
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    cfg = results.get("config", {})
    rules = " or ".join(cfg.get("budget_rules") or [str(cfg.get("budget_rule", "?"))])
    ax.set_title(title if title is not None else f"Table II: success rate (baselines: {cfg.get('budget_limit', '?')} {rules})",
                 fontsize=9)
    fig.tight_layout()
    return fig


def episode_length_hist(results: Mapping, methods: Sequence[str] | None = None, ax=None, bins=None,
                        title: str | None = None):
    """Histograms (step outlines) of the episode length in actions (the final CAPTURE
    included) per method, with each median marked and the baselines' budget as a dashed
    line. Returns the figure."""
    plt = pyplot()
    names = list(methods) if methods is not None else sorted(results["episodes"], key=ep.method_sort_key)
    missing = [m for m in names if m not in results["episodes"]]
    if missing:
        raise InputError(f"no episodes of {missing} in these results (have: {', '.join(results['episodes'])})")
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 3.4))
    fig = ax.figure
    steps = {m: np.array([r["steps"] for r in results["episodes"][m]], dtype=np.int64) for m in names}
    top = max([int(s.max()) for s in steps.values() if s.size] + [1])
    bins = bins if bins is not None else np.arange(0.5, top + 1.5, 1 if top <= 40 else max(1, top // 40))
    cmap = plt.get_cmap("tab10")
    labels = dict(zip(names, _labels(results, names)))
    for k, m in enumerate(names):
        s = steps[m]
        if not s.size:
            continue
        label = f"{labels[m]} (median {np.median(s):g})"
        ax.hist(s, bins=bins, histtype="step", linewidth=1.4, color=cmap(k % 10), label=label)
        ax.axvline(float(np.median(s)), color=cmap(k % 10), linewidth=0.8, linestyle=":")
    limit = results.get("config", {}).get("budget_limit")
    if limit is not None:
        ax.axvline(limit + 1, color="#444444", linestyle="--", linewidth=0.9,
                   label=f"budget: {limit} + CAPTURE = {limit + 1}")
    ax.set_xlabel("episode length (actions, CAPTURE included)", fontsize=8)
    ax.set_ylabel("episodes", fontsize=8)
    ax.legend(fontsize=7)
    ax.set_title(title if title is not None else "Episode lengths", fontsize=9)
    fig.tight_layout()
    return fig


def _render(renderer, pose):
    from ..world.navigation import Pose

    pose = pose if isinstance(pose, Pose) else Pose(*pose)
    if hasattr(renderer, "render_rgb"):
        return renderer.render_rgb(pose)
    v = renderer.render(pose)
    return v.rgb if hasattr(v, "rgb") else np.asarray(v)


def initial_vs_captured(records: Sequence[Mapping], renderer_for: Callable | None = None, k: int = 4,
                        size: int = 160, title: str | None = None, pick: str = "spread"):
    """A filmstrip of ``k`` episodes: the initial views on the top row, the captured photos
    below, captioned with scene, scores and tau. ``pick``: 'spread' (evenly over the records)
    or 'first'. ``renderer_for(scene_key)`` gives an object with ``render_rgb(pose)`` (or
    ``render``); default: a ``Renderer(scene, size, size)`` per scene, closed afterwards.
    Returns the figure."""
    recs = list(records)
    if not recs:
        raise InputError("no episode records to show")
    if k < 1:
        raise InputError(f"k must be >= 1, got {k}")
    k = min(int(k), len(recs))
    if pick == "spread":
        idx = np.unique(np.linspace(0, len(recs) - 1, k).round().astype(int))
    elif pick == "first":
        idx = np.arange(k)
    else:
        raise InputError(f"pick must be 'spread' or 'first', got {pick!r}")
    chosen = [recs[i] for i in idx]
    own: dict = {}

    def renderer(key):
        if renderer_for is not None:
            return renderer_for(key)
        if key not in own:
            from ..world.render import Renderer
            from ..world.scenes import make_scene

            own[key] = Renderer(make_scene(*key), int(size), int(size))
        return own[key]

    try:
        top, bottom, cap_top, cap_bottom = [], [], [], []
        for r in chosen:
            fam, _, seed = str(r["scene"]).partition("/")
            key = (r.get("family", fam), int(r.get("scene_seed", seed)))
            rend = renderer(key)
            top.append(_render(rend, r["start_pose"]))
            bottom.append(_render(rend, r["final_pose"]))
            cap_top.append(f"{r['scene']} #{r.get('episode', '?')}\ninitial {r['start_score']:.2f} (tau {r['tau']:.2f})")
            mark = "success" if r["success"] else "below tau"
            cap_bottom.append(f"captured {r['final_score']:.2f}, {mark}\n{r['steps']} steps")
    finally:
        for rd in own.values():
            rd.close()
    return filmstrip(top + bottom, cap_top + cap_bottom, ncols=len(chosen),
                     title=title if title is not None else "initial view (top) vs captured photo (bottom)")


def agent_learning_curves(rows: Sequence[Mapping], title: str | None = None, paper_steps: int | None = None):
    """Success rate, episode reward and episode length against training steps (rows from
    :func:`autophoto.agents.ppo.read_progress` or a shipped card's ``learning_curve``)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.4))
    for ax, key, label in zip(axes, ("success_rate", "ep_reward", "ep_length"),
                              ("training success rate (last 200 episodes)", "episode reward", "episode length")):
        pts = [(r["steps"], r[key]) for r in rows if key in r]
        if pts:
            x, y = np.array(pts).T
            ax.plot(x, y, color="#4f81bd")
        ax.set_xlabel("environment steps")
        ax.set_title(label, fontsize=9)
        if paper_steps:
            ax.axvline(paper_steps, color="#999999", ls=":", lw=1)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


__all__ = ["table2_bars", "episode_length_hist", "initial_vs_captured", "agent_learning_curves", "action_histogram",
           "policy_trace_figure", "table3_bars", "table3_learning_curves", "move_mix_bars", "headings_vs_success",
           "smooth_curve", "seed_band"]


def action_histogram(actions: Sequence[int], ax=None, title: str | None = None, n_actions: int = 9):
    """The share of each action over many steps (one bar an action, CAPTURE included), e.g.
    every action the shipped agent took in a set of episodes. Returns the figure."""
    from ..constants import ACTION_NAMES

    plt = pyplot()
    a = np.asarray(list(actions), dtype=int)
    if a.size == 0:
        raise InputError("no actions to count")
    if a.min() < 0 or a.max() >= n_actions:
        raise InputError(f"actions must be in 0..{n_actions - 1}, got {a.min()}..{a.max()}")
    share = np.bincount(a, minlength=n_actions) / a.size
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 2.8))
    names = [ACTION_NAMES[i] for i in range(n_actions)]
    bars = ax.bar(names, 100 * share, color="#4f81bd")
    for b, s in zip(bars, share):
        ax.text(b.get_x() + b.get_width() / 2, b.get_height(), f"{100 * s:.1f}", ha="center", va="bottom",
                fontsize=7)
    ax.set_ylabel("share of actions (%)")
    ax.tick_params(axis="x", labelsize=8, labelrotation=30)
    ax.set_title(title or f"{a.size} actions", fontsize=10)
    return ax.figure


def policy_trace_figure(trace: Mapping, actions: Sequence[int] | None = None, title: str | None = None):
    """Along an episode (from :func:`autophoto.runtime.photographer.policy_trace`): the policy's
    action probabilities as a heat map (actions by step, the chosen action outlined) above the
    aesthetic score and the critic's value. Returns the figure."""
    from ..constants import ACTION_NAMES

    plt = pyplot()
    probs = np.asarray(trace["probs"])
    t, n = probs.shape
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(max(6.0, 0.35 * t + 2), 5), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 2]})
    im = a1.imshow(probs.T, aspect="auto", cmap="viridis", vmin=0, vmax=1, interpolation="nearest")
    a1.set_yticks(range(n), [ACTION_NAMES[i] for i in range(n)], fontsize=7)
    if actions is not None:
        acts = list(actions)[:t]
        a1.scatter(range(len(acts)), acts, marker="s", s=60, facecolors="none", edgecolors="r", lw=1.2,
                   label="chosen")
        a1.legend(fontsize=7, loc="upper right")
    fig.colorbar(im, ax=a1, label="probability", fraction=0.03)
    a2.plot(trace["score"], "o-", label="aesthetic score phi", color="#e67e22")
    a2.plot(trace["value"], "s--", label="critic's value V", color="#4f81bd")
    a2.set_xlabel("step")
    a2.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _table3_rows(t3: Mapping) -> list[tuple[str, Mapping]]:
    from ..evaluation.ablate import VARIANTS

    rows = [(v, t3["variants"][v]) for v in VARIANTS if v in t3.get("variants", {})]
    if not rows:
        raise InputError("no finished variant in this Table III (run `autophoto ablate` first)")
    return rows


def table3_bars(t3: Mapping, ax=None, paper: bool = True, title: str | None = None):
    """Table III as grouped bars: success (%) per variant x family with binomial-SE error bars
    (and, where a variant has a second training seed, the seeds' spread as a thicker bar), the
    paper's row (Gibson for apartments, Replica for lofts) as black diamonds. ``t3``: from
    :func:`autophoto.evaluation.ablate.table3`. Returns the figure."""
    plt = pyplot()
    rows = _table3_rows(t3)
    fams = sorted({f for _, r in rows for f in r["families"]}, key=ep.family_sort_key)
    if ax is None:
        _, ax = plt.subplots(figsize=(max(5.5, 1.2 * len(rows) + 1.5), 3.6))
    fig = ax.figure
    width = 0.8 / max(len(fams), 1)
    x = np.arange(len(rows))
    marked = spread_marked = False
    for k, fam in enumerate(fams):
        off = (k - (len(fams) - 1) / 2) * width
        vals = [100 * r["families"][fam]["success_rate"] if fam in r["families"] else np.nan for _, r in rows]
        errs = [100 * r["families"][fam]["success_se"] if fam in r["families"] else 0.0 for _, r in rows]
        ax.bar(x + off, vals, width * 0.95, yerr=errs, capsize=2, color=_family_color(fam, k),
               label=ep.FAMILY_LABELS.get(fam, fam), error_kw=dict(linewidth=0.8))
        for xi, (_, r), v in zip(x, rows, vals):
            sp = r.get("seed_spread", {}).get(fam)
            if sp is not None:
                ax.errorbar(xi + off, v, yerr=100 * sp, fmt="none", ecolor="#333333", elinewidth=2.2, capsize=0,
                            label=None if spread_marked else "seed-to-seed spread (sd)")
                spread_marked = True
        if paper:
            pts = [(xi + off, r["paper"][fam][0]) for xi, (_, r) in zip(x, rows) if (r.get("paper") or {}).get(fam)]
            if pts:
                px, py = zip(*pts)
                ax.plot(px, py, "D", color="black", markersize=4, zorder=5,
                        label=None if marked else "paper (Gibson / Replica)")
                marked = True
    ax.set_xticks(x)
    ax.set_xticklabels([r["label"] for _, r in rows], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("success  phi(s_T) > tau  (%)", fontsize=8)
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    steps = t3.get("config", {}).get("steps")
    ax.set_title(title if title is not None else f"Table III: ablations ({steps:,} training steps each)" if steps
                 else "Table III: ablations", fontsize=9)
    fig.tight_layout()
    return fig


#: how :func:`move_mix_bars` groups the moves, with a colour each
_MOVE_GROUPS = (("forward", ("forward",), "#2e7d32"), ("backward", ("backward",), "#81c784"),
                ("turn right", ("right10", "right30", "right90"), "#1f77b4"),
                ("turn left", ("left10", "left30", "left90"), "#aec7e8"), ("blocked", ("blocked",), "#bbbbbb"))


def move_mix_bars(t3: Mapping, family: str | None = None, ax=None, title: str | None = None):
    """Where every variant's moves go, over its whole evaluation: one stacked bar a variant,
    the share (%) of forward, backward, right-turn, left-turn and blocked moves (from the Table
    III rows' ``moves``, :func:`autophoto.evaluation.protocol.move_counts`; ``family``: one
    family, default all pooled), the mean number of moves per episode beside each bar. A
    variant that walks shows green; one that spins in place, blue. Returns the figure."""
    plt = pyplot()
    rows = [(n, r) for n, r in _table3_rows(t3) if any("moves" in f for f in r["families"].values())]
    if not rows:
        raise InputError("no move counts in this Table III (rows made before `moves` was recorded): rebuild it "
                         "with autophoto.evaluation.ablate.table3 from the grid's eval records")
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 0.45 * len(rows) + 1.4))
    fig = ax.figure
    y = np.arange(len(rows))[::-1]
    left = np.zeros(len(rows))
    totals, eps = [], []
    for _, r in rows:
        fams = [f for k, f in r["families"].items() if (family is None or k == family) and "moves" in f]
        counts = {k: sum(f["moves"].get(k, 0) for f in fams) for k in {k for f in fams for k in f["moves"]}}
        totals.append(counts)
        eps.append(sum(int(f["n"]) for f in fams))
    for label, kinds, color in _MOVE_GROUPS:
        share = np.array([100 * sum(c.get(k, 0) for k in kinds) / max(sum(c.values()), 1) for c in totals])
        ax.barh(y, share, left=left, color=color, label=label, height=0.7)
        for yi, l0, w in zip(y, left, share):
            if w >= 6:
                ax.text(l0 + w / 2, yi, f"{w:.0f}", ha="center", va="center", fontsize=7)
        left += share
    for yi, c, n in zip(y, totals, eps):
        ax.text(101, yi, f"{sum(c.values()) / max(n, 1):.1f} moves/ep.", va="center", fontsize=7)
    ax.set_yticks(y)
    ax.set_yticklabels([r["label"] for _, r in rows], fontsize=8)
    ax.set_xlim(0, 118)
    ax.set_xticks([0, 25, 50, 75, 100])
    ax.set_xlabel("share of moves (%)", fontsize=8)
    handles, labels = ax.get_legend_handles_labels()
    fam = ep.FAMILY_LABELS.get(family, family) if family else "all families"
    ax.set_title(title if title is not None else f"Moves of each variant over its evaluation ({fam})", fontsize=9)
    bottom = 0.3 / fig.get_figheight()  # room under the axes for one row of legend, in figure units
    fig.legend(handles, labels, fontsize=7, ncol=5, loc="lower center", frameon=False)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return fig


def headings_vs_success(t3: Mapping, ax=None, title: str | None = None):
    """One point per trained agent of a Table III (every variant, every seed) and family: the
    mean number of distinct headings it faced in an episode (``mean_headings``) against its
    success rate (%), with the SE as an error bar, the variant's label beside it, and the
    correlation per family in the legend. Does an agent that looks around more succeed more?
    Returns the figure."""
    plt = pyplot()
    pts: dict[str, list] = {}
    for _, r in _table3_rows(t3):
        for seed, s in sorted((r.get("seeds") or {"0": {}}).items()):
            # a seed without its own summaries is the main seed, whose summaries are the row's
            for fam, f in s.get("families", r["families"] if seed == "0" else {}).items():
                if f.get("mean_headings") is not None:
                    tag = r["label"] + (f" (seed {seed})" if len(r.get("seeds", {})) > 1 else "")
                    pts.setdefault(fam, []).append((f["mean_headings"], 100 * f["success_rate"],
                                                    100 * f["success_se"], tag))
    if not pts:
        raise InputError("no headings seen in this Table III (rows made before `mean_headings` was recorded): "
                         "rebuild it with autophoto.evaluation.ablate.table3 from the grid's eval records")
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 4.5))
    for k, (fam, rows) in enumerate(pts.items()):
        x, y, e, tags = (np.array(c) if i < 3 else c for i, c in enumerate(zip(*rows)))
        r = np.corrcoef(x, y)[0, 1] if len(rows) > 2 else float("nan")
        ax.errorbar(x, y, yerr=e, fmt="o", color=_family_color(fam, k), capsize=2, ms=5,
                    label=f"{ep.FAMILY_LABELS.get(fam, fam)}: r = {r:.2f} over {len(rows)} agents")
        for xi, yi, t in zip(x, y, tags):
            ax.annotate(t, (xi, yi), xytext=(4, 2), textcoords="offset points", fontsize=6)
    ax.set_xlabel("distinct headings faced in an episode (mean)", fontsize=8)
    ax.set_ylabel("success (%)", fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title if title is not None else "Looking around and succeeding: every trained agent of Table III",
                 fontsize=9)
    ax.figure.tight_layout()
    return ax.figure


def smooth_curve(xs, ys, window: int = 5) -> np.ndarray:
    """``ys`` (ordered by ``xs``) smoothed by a centred moving average over ``window`` points (an
    odd window; shortened at the ends, so the first and last points average fewer neighbours).
    Returns the smoothed values in the order of sorted ``xs``."""
    xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    if xs.shape != ys.shape or xs.ndim != 1 or not len(xs):
        raise InputError("a curve needs as many steps as values, at least one")
    if int(window) < 1:
        raise InputError(f"window must be >= 1, got {window!r}")
    ys = ys[np.argsort(xs, kind="stable")]
    half = int(window) // 2
    c = np.concatenate([[0.0], np.cumsum(ys)])
    lo = np.maximum(np.arange(len(ys)) - half, 0)
    hi = np.minimum(np.arange(len(ys)) + half + 1, len(ys))
    return (c[hi] - c[lo]) / (hi - lo)


def seed_band(curves: Sequence[Sequence[tuple[float, float]]], window: int = 5, points: int = 100,
              band: str = "minmax") -> dict:
    """One variant's training curves at several seeds, each ``[(steps, value), ...]``, as one
    smoothed curve with a band across seeds: each curve smoothed (:func:`smooth_curve`), put on a
    common grid of ``points`` steps over the range every seed covers (linear interpolation),
    then their mean and a band, the seeds' minimum and maximum (``band="minmax"``) or the mean
    ± their standard deviation (``"std"``; a single seed's band is its curve). Returns ``{"steps",
    "mean", "lo", "hi", "n_seeds"}`` as arrays (``n_seeds`` an int)."""
    if band not in ("minmax", "std"):
        raise InputError(f"band must be 'minmax' or 'std', got {band!r}")
    curves = [sorted((float(x), float(y)) for x, y in c) for c in curves if len(c)]
    if not curves:
        raise InputError("no curve with a point")
    start, stop = max(c[0][0] for c in curves), min(c[-1][0] for c in curves)
    if stop < start:
        raise InputError(f"the seeds' curves cover no common steps (from {start:g} to {stop:g})")
    grid = np.linspace(start, stop, int(points)) if stop > start else np.array([start])
    ys = np.stack([np.interp(grid, [x for x, _ in c], smooth_curve([x for x, _ in c], [y for _, y in c], window))
                   for c in curves])
    mean = ys.mean(axis=0)
    if band == "minmax":
        lo, hi = ys.min(axis=0), ys.max(axis=0)
    else:
        sd = ys.std(axis=0, ddof=1) if len(ys) > 1 else np.zeros_like(mean)
        lo, hi = mean - sd, mean + sd
    return {"steps": grid, "mean": mean, "lo": lo, "hi": hi, "n_seeds": len(curves)}


def table3_learning_curves(t3: Mapping, key: str = "success_rate", title: str | None = None, window: int = 5,
                           band: str = "minmax"):
    """The training curves of a Table III, one panel a variant: the variant's curve smoothed over
    ``window`` logged points (the mean over its seeds) with a band across its training seeds
    (:func:`seed_band`: their minimum to maximum, or ± their standard deviation), and the full
    model's smoothed curve in grey in every other panel, for reference. ``key``: the training
    success rate (default) or ``ep_length``."""
    plt = pyplot()
    rows = _table3_rows(t3)
    bands = {}
    for name, r in rows:
        curves = [[(c["steps"], c[key]) for c in s.get("learning_curve", ()) if c.get(key) is not None]
                  for _, s in sorted(r["seeds"].items())]
        curves = [c for c in curves if c]
        if curves:
            bands[name] = (r["label"], seed_band(curves, window=window, band=band))
    if not bands:
        raise InputError(f"no learning curve with {key!r} in this Table III")
    n = len(bands)
    ncols = min(n, 4)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 2.5 * nrows), sharex=True, sharey=True,
                             squeeze=False)
    cmap = plt.get_cmap("tab10")
    ref = bands.get("full")
    what = {"success_rate": "training success", "ep_length": "episode length"}.get(key, key)
    for k, (ax, (name, (label, b))) in enumerate(zip(axes.flat, bands.items())):
        if ref is not None and name != "full":
            ax.plot(ref[1]["steps"], ref[1]["mean"], color="0.6", linewidth=1.0, label=ref[0])
        colour = cmap(k % 10)
        seeds = f"{b['n_seeds']} seeds" if b["n_seeds"] > 1 else "1 seed"
        ax.plot(b["steps"], b["mean"], color=colour, linewidth=1.6, label=f"{label} ({seeds})")
        if b["n_seeds"] > 1:
            ax.fill_between(b["steps"], b["lo"], b["hi"], color=colour, alpha=0.25, linewidth=0,
                            label="seed " + ("range" if band == "minmax" else "mean ± sd"))
        ax.set_title(label, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="lower right" if key == "success_rate" else "upper right")
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("environment steps", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel(what, fontsize=8)
    fig.suptitle(title or f"Table III: the variants' training curves ({what}, smoothed over {window} points)",
                 fontsize=9)
    fig.tight_layout()
    return fig


def save_table2_figures(results: Mapping, folder):
    """Table II's bar chart (``table2.png``) and the episode lengths (``episode_lengths.png``) of
    ``results`` into ``folder``; returns the folder."""
    from pathlib import Path

    from .figures import save_figure

    out = Path(folder)
    save_figure(table2_bars(results), out / "table2.png")
    save_figure(episode_length_hist(results), out / "episode_lengths.png")
    return out
