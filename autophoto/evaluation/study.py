"""The user study of paper Sec. 7, with simulated participants (REFERENCE.md "Human study").

The paper showed Amazon Mechanical Turk workers pairs (initial view, photo captured by
AutoPhoto) in shuffled order and asked which is more aesthetic (left / right / tie); three
sentinel pairs of identical images filtered out careless workers; a judgement scores 1 when
the captured photo is preferred, 0.5 for a tie, 0 for the initial view. Result: 0.63 +- 0.01
(standard error) over 1792 judgements from 28 valid surveys (64 photos each), and a t-test
against 0.5 rejects the null (p < 0.05).

Here participant ``i`` is one rater of the aesthetics :class:`~autophoto.aesthetics.rater.Panel`
(distinct raters while the panel is large enough) and answers a real pair with
``panel.compare(left, right, rng, rater=r)``: the rater's noiseless score of each view plus
per-view judgement noise, a tie within the panel's tie band ``tie_margin``.

Sentinels. On two identical views ``Panel.compare`` adds INDEPENDENT noise to each copy, so
it says 'tie' only when the noise difference falls inside the tie band: with the default
panel (``compare_noise`` 0.5, ``tie_margin`` 0.25) 27.6 % of the time, and all three sentinels
of a participant only 2.1 % of the time. A person looking at two identical images sees no
difference at all, so the default ``sentinel_rule='tie_band'`` answers a sentinel with the
panel's tie band applied to the participant's NOISELESS score difference (0 on identical
views: 'tie'). The sentinels then catch what they caught in the paper, careless workers:
each simulated participant is, with probability ``careless_rate``, careless and answers
EVERY pair (sentinels too) uniformly at random among left / right / tie, and passes the
three sentinels with probability 1/27. With the default 0.4, about 28 of the default 46
participants are kept (the paper kept 28 surveys; a comment in its source counts 46 workers). ``sentinel_rule='compare'`` answers
sentinels with the noisy ``compare`` (the literal reading; it drops ~98 % of participants).
A duck-typed panel without ``raters`` / ``tie_margin`` answers sentinels through its
``compare``. The paper's second filter (at least 1 s per judgement) has no simulated analogue.

The study with people (:mod:`autophoto.evaluation.studyweb`, ``autophoto study serve``) shows the
same pairs (:func:`pairs_from_records`), and its analysis uses the same statistics
(:func:`preference_stats`, :func:`passes_sentinels`); these participants
(:func:`simulated_panelists`, :class:`SimulatedParticipant`) take it through its HTTP endpoints
(``autophoto study simulate``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..constants import STUDY_SENTINELS
from ..errors import InputError

PAPER_STUDY = {
    "citation": "AlZayer, Lin, Bala. AutoPhoto, IROS 2021, Sec. 7 (user study on Amazon Mechanical Turk)",
    "mean": 0.63, "se": 0.01, "n_judgements": 1792, "n_participants_kept": 28, "n_photos": 64,
}
ANSWERS = ("left", "right", "tie")
SENTINEL_RULES = ("tie_band", "compare")
DEFAULT_CARELESS_RATE = 0.4


def _scene_key(scene) -> tuple[str, int]:
    if isinstance(scene, str):
        fam, _, seed = scene.partition("/")
        return fam, int(seed)
    return str(scene[0]), int(scene[1])


def _pose(p):
    from ..world.navigation import Pose

    return p if isinstance(p, Pose) else Pose(*p)


def pairs_from_records(records: Sequence[Mapping], n: int | None = None, seed: int = 0) -> list[tuple]:
    """``[(scene_key, initial_pose, captured_pose)]`` from evaluation records; with ``n``, a
    seeded sample of ``n`` episodes (paper: 64 photos), kept in record order."""
    recs = list(records)
    if n is not None:
        if n < 1:
            raise InputError(f"n must be >= 1, got {n}")
        if n < len(recs):
            idx = np.sort(np.random.default_rng([int(seed), 64]).choice(len(recs), int(n), replace=False))
            recs = [recs[i] for i in idx]
    return [(_scene_key(r["scene"]), _pose(r["start_pose"]), _pose(r["final_pose"])) for r in recs]


def _noiseless_answer(panel, left, right, rater: int) -> str:
    """'a' / 'b' / 'tie' from the rater's noiseless scores and the panel's tie band."""
    if left is right:
        return "tie"  # identical views: a difference of exactly 0
    r = panel.raters[rater]
    d = r.score(left) - r.score(right)
    return "a" if d > panel.tie_margin else "b" if d < -panel.tie_margin else "tie"


def judgement_score(answer: str, captured_left: bool) -> float:
    """A judgement's preference score: 1 when the captured photo is preferred, 0 for the initial
    view, 0.5 for a tie (``answer`` one of :data:`ANSWERS`, ``captured_left`` where it was shown)."""
    if answer == "tie":
        return 0.5
    if answer not in ANSWERS:
        raise InputError(f"unknown answer {answer!r}; expected one of {', '.join(ANSWERS)}")
    return 1.0 if (answer == "left") == bool(captured_left) else 0.0


def passes_sentinels(answers: Sequence[str]) -> bool:
    """The paper's sentinel rule: a participant is kept when every sentinel (two identical
    images) was answered 'tie'."""
    return all(a == "tie" for a in answers)


def preference_stats(scores: Sequence[float]) -> dict:
    """The study's statistics of a list of judgement scores (1 / 0.5 / 0): ``mean``, its standard
    error ``se`` (``std(ddof=1) / sqrt(n)``), ``n_judgements``, ``counts`` (captured / initial / tie)
    and a one-sample t-test against 0.5: ``t``, two-sided ``p`` and one-sided ``p_greater`` (None
    when fewer than two judgements or all equal). Shared by the simulated study and the web
    study's analysis (:mod:`autophoto.evaluation.studyweb`)."""
    from scipy import stats

    x = np.asarray(list(scores), dtype=np.float64)
    n = len(x)
    counts = {"captured": int((x == 1.0).sum()), "initial": int((x == 0.0).sum()),
              "tie": int((x == 0.5).sum())}
    out = {"mean": float(x.mean()) if n else None,
           "se": float(x.std(ddof=1) / math.sqrt(n)) if n > 1 else None,
           "n_judgements": n, "counts": counts, "t": None, "p": None, "p_greater": None}
    if n > 1 and float(x.std()) > 0:
        two = stats.ttest_1samp(x, 0.5)
        one = stats.ttest_1samp(x, 0.5, alternative="greater")
        out.update(t=float(two.statistic), p=float(two.pvalue), p_greater=float(one.pvalue))
    return out


def simulated_panelists(panel, n_participants: int, seed: int = 0, careless_rate: float = DEFAULT_CARELESS_RATE,
                        start: int = 0) -> list[tuple[int, int, bool, np.random.Generator]]:
    """``[(i, rater, careless, rng)]`` of simulated participants ``start .. start + n - 1``: the
    participants of :func:`preference_study` with that ``seed`` (distinct raters of ``panel`` while
    it is large enough, each careless with probability ``careless_rate``); ``rng`` is the
    participant's own generator, to be used for its choices and answers."""
    n_raters = len(panel) if hasattr(panel, "__len__") else int(start + n_participants)
    order = np.random.default_rng([int(seed), 0x5747]).permutation(n_raters)
    out = []
    for i in range(int(start), int(start + n_participants)):
        prng = np.random.default_rng([int(seed), 0x5747, i])
        careless = bool(prng.random() < float(careless_rate))
        out.append((i, int(order[i % n_raters]), careless, prng))
    return out


class SimulatedParticipant:
    """One simulated participant of the preference study: rater ``rater`` of ``panel`` answering
    with its own generator ``rng``. A careless one answers every pair (sentinels too) uniformly at
    random among left / right / tie; the others answer a pair with ``panel.compare`` and a sentinel
    by ``sentinel_rule`` (module docstring). Views are what the panel compares (analysed views for
    the real :class:`~autophoto.aesthetics.rater.Panel`)."""

    def __init__(self, panel, rater: int, careless: bool, rng: np.random.Generator,
                 sentinel_rule: str = "tie_band"):
        if sentinel_rule not in SENTINEL_RULES:
            raise InputError(f"unknown sentinel_rule {sentinel_rule!r}; use one of {', '.join(SENTINEL_RULES)}")
        self.panel, self.rater, self.careless, self.rng = panel, int(rater), bool(careless), rng
        self.noiseless = sentinel_rule == "tie_band" and hasattr(panel, "raters") and hasattr(panel, "tie_margin")

    def answer(self, left, right) -> str:
        """'left', 'right' or 'tie' for a real pair."""
        if self.careless:
            return ANSWERS[int(self.rng.integers(0, 3))]
        raw = self.panel.compare(left, right, self.rng, rater=self.rater)
        if raw not in ("a", "b", "tie"):
            raise ValueError(f"panel.compare returned {raw!r}; expected 'a', 'b' or 'tie'")
        return {"a": "left", "b": "right"}[raw] if raw != "tie" else "tie"

    def answer_sentinel(self, view) -> str:
        """The answer to a sentinel: ``view`` shown twice."""
        if self.careless:
            return ANSWERS[int(self.rng.integers(0, 3))]
        raw = (_noiseless_answer(self.panel, view, view, self.rater) if self.noiseless
               else self.panel.compare(view, view, self.rng, rater=self.rater))
        return {"a": "left", "b": "right"}.get(raw, "tie")


def study_items(rng: np.random.Generator, n_pairs: int, k: int, n_sentinels: int = STUDY_SENTINELS) -> list:
    """One participant's items in the order shown: ``[('pair', j) | ('sentinel', j)]``, ``k``
    pairs (a random choice of the ``n_pairs``; every pair, then again, when ``k`` is larger) and
    ``n_sentinels`` sentinels (the view of a random pair shown twice), shuffled, drawn from ``rng``."""
    if k <= n_pairs:
        chosen = [int(j) for j in rng.permutation(n_pairs)[:k]]
    else:  # more judgements than pairs: every pair, then again, ...
        chosen = [int(j) for j in np.concatenate([rng.permutation(n_pairs) for _ in range(-(-k // n_pairs))])[:k]]
    sentinel_src = [int(j) for j in rng.choice(n_pairs, int(n_sentinels), replace=n_sentinels > n_pairs)]
    items = [("pair", j) for j in chosen] + [("sentinel", j) for j in sentinel_src]
    return [items[t] for t in rng.permutation(len(items))]


def preference_study(pairs: Sequence, renderer_for: Callable | None = None, panel=None, n_participants: int = 46,
                     judgements_per_participant: int | None = None, seed: int = 0,
                     careless_rate: float = DEFAULT_CARELESS_RATE, sentinel_rule: str = "tie_band",
                     n_sentinels: int = STUDY_SENTINELS, size: int = 128) -> dict:
    """Simulated "initial view vs captured photo" preference study (paper Sec. 7).

    ``pairs``: ``[(scene_key, initial_pose, captured_pose)]`` (see :func:`pairs_from_records`);
    ``renderer_for(scene_key)``: an object with ``render(pose)`` returning a View with depth
    and segmentation (default: a cached ``Renderer(scene, size, size)`` of the scene, closed at the end);
    ``panel``: the simulated raters (default ``Panel()``); ``judgements_per_participant``:
    pairs each participant judges (default all: the paper's 64 photos x 28 surveys = 1792).

    Every participant sees its pairs and ``n_sentinels`` sentinels (two copies of one view)
    in a shuffled order, each pair's two views in a random left/right order. Participants
    who do not answer 'tie' on every sentinel are dropped (see the module docstring for the
    sentinel rule and the careless participants). Returns the mean preference score of the
    kept participants' judgements (1 captured / 0.5 tie / 0 initial), its standard error,
    counts, a one-sample t-test against 0.5 (two-sided ``p`` and one-sided ``p_greater``)
    and per-participant details.
    """
    pairs = [(_scene_key(k), a, b) for k, a, b in pairs]
    if not pairs:
        raise InputError("the study needs at least one (scene, initial pose, captured pose) pair")
    if sentinel_rule not in SENTINEL_RULES:
        raise InputError(f"unknown sentinel_rule {sentinel_rule!r}; use one of {', '.join(SENTINEL_RULES)}")
    if isinstance(n_participants, bool) or not isinstance(n_participants, (int, np.integer)) or n_participants < 1:
        raise InputError(f"n_participants must be a positive integer, got {n_participants!r}")
    if not 0.0 <= float(careless_rate) <= 1.0:
        raise InputError(f"careless_rate must be in [0, 1], got {careless_rate!r}")
    if not isinstance(n_sentinels, (int, np.integer)) or n_sentinels < 0:
        raise InputError(f"n_sentinels must be an integer >= 0, got {n_sentinels!r}")
    k = len(pairs) if judgements_per_participant is None else int(judgements_per_participant)
    if k < 1:
        raise InputError(f"judgements_per_participant must be >= 1, got {judgements_per_participant!r}")
    from ..aesthetics.rater import Panel, analyse

    panel = panel if panel is not None else Panel()
    real_panel = isinstance(panel, Panel)

    own: dict = {}

    def renderer(key):
        if renderer_for is not None:
            return renderer_for(key)
        if key not in own:
            from ..world.render import Renderer
            from ..world.scenes import make_scene

            own[key] = Renderer(make_scene(*key), int(size), int(size))
        return own[key]

    views: dict = {}

    def view(key, pose):
        vk = (key, tuple(pose))
        if vk not in views:
            v = renderer(key).render(pose)
            # the real panel analyses a view once (compare accepts the analysis)
            views[vk] = analyse(v) if real_panel else v
        return views[vk]

    try:
        participants, kept_scores = [], []
        for i, r, careless, prng in simulated_panelists(panel, int(n_participants), seed, careless_rate):
            who = SimulatedParticipant(panel, r, careless, prng, sentinel_rule)
            scores, sentinel_answers = [], []
            for kind, j in study_items(prng, len(pairs), k, int(n_sentinels)):
                key, init_pose, cap_pose = pairs[j]
                if kind == "sentinel":
                    sentinel_answers.append(who.answer_sentinel(view(key, init_pose if prng.random() < 0.5 else cap_pose)))
                    continue
                captured_left = bool(prng.random() < 0.5)
                vi, vc = view(key, init_pose), view(key, cap_pose)
                scores.append(judgement_score(who.answer(*((vc, vi) if captured_left else (vi, vc))), captured_left))
            kept = passes_sentinels(sentinel_answers)
            participants.append({"participant": i, "rater": r, "careless": careless, "kept": kept,
                                 "sentinel_answers": sentinel_answers, "n_judgements": len(scores),
                                 "mean_score": float(np.mean(scores))})
            if kept:
                kept_scores.extend(scores)
    finally:
        for r in own.values():
            r.close()

    st = preference_stats(kept_scores)
    return {
        "mean": st["mean"], "se": st["se"], "n_judgements": st["n_judgements"],
        "n_participants": int(n_participants),
        "n_kept": sum(p["kept"] for p in participants),
        "n_dropped": sum(not p["kept"] for p in participants),
        "n_careless": sum(p["careless"] for p in participants),
        "n_careless_kept": sum(p["careless"] and p["kept"] for p in participants),
        "counts": st["counts"],
        "t": st["t"], "p": st["p"], "p_greater": st["p_greater"],
        "n_pairs": len(pairs), "judgements_per_participant": k, "n_sentinels": int(n_sentinels),
        "sentinel_rule": sentinel_rule, "careless_rate": float(careless_rate), "seed": int(seed),
        "panel": getattr(panel, "hash", type(panel).__name__),
        "participants": participants,
        "paper": PAPER_STUDY,
    }


def format_study(res: Mapping) -> str:
    """One paragraph: the simulated result next to the paper's."""
    if not res["n_judgements"]:
        return (f"no judgements kept: all {res['n_participants']} participants failed the sentinels "
                f"(rule {res['sentinel_rule']!r})")
    se = f" ± {res['se']:.3f}" if res["se"] is not None else ""
    t = f", t = {res['t']:.2f}, p = {res['p']:.2g} (one-sided {res['p_greater']:.2g})" if res["t"] is not None else ""
    p = res["paper"]
    return (f"preference score {res['mean']:.3f}{se} over {res['n_judgements']} judgements from "
            f"{res['n_kept']} of {res['n_participants']} participants (dropped {res['n_dropped']} on the sentinels)"
            f"{t}; paper: {p['mean']:.2f} ± {p['se']:.2f} over {p['n_judgements']} judgements")


__all__ = ["preference_study", "pairs_from_records", "format_study", "PAPER_STUDY", "ANSWERS", "SENTINEL_RULES",
           "DEFAULT_CARELESS_RATE", "preference_stats", "judgement_score", "passes_sentinels", "simulated_panelists",
           "SimulatedParticipant", "study_items"]
