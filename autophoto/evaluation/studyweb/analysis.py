"""The web study's statistics, those of the simulated study (one code path:
:func:`autophoto.evaluation.study.preference_stats`, :func:`~autophoto.evaluation.study.passes_sentinels`).

A participant counts once every item is answered (``include_partial`` counts the others too).
It is kept when it answered 'tie' on every sentinel (the paper's first filter) and, for a person,
when its median response time is at least ``min_median_ms`` (the paper's second filter: more than
1 s per judgement, median); simulated participants have no reaction time and are exempt (as in
the simulated study, which has no analogue of that filter). The preference score of the kept
participants' judgements (1 captured / 0.5 tie / 0 initial), its standard error and a one-sample
t-test against 0.5, overall and per method when the study holds several.
"""

from __future__ import annotations

import csv
import io
import statistics
from collections.abc import Mapping
from pathlib import Path

from ..study import PAPER_STUDY, format_study, passes_sentinels, preference_stats
from .store import read_rows

#: The paper's response-time filter: more than 1 s per judgement (median) across all pairs.
PAPER_MIN_MEDIAN_MS = 1000
CSV_COLUMNS = ("participant", "participant_kind", "kept", "position", "item", "kind", "pair", "method", "scene",
               "placement", "answer", "score", "answered_at", "response_ms", "server_ms")


def analyze(db, min_median_ms: float = PAPER_MIN_MEDIAN_MS, include_partial: bool = False) -> dict:
    """The study's result from database ``db``: the keys of the simulated study's result
    (``mean``, ``se``, ``n_judgements``, ``n_participants``, ``n_kept``, ``n_dropped`` on the
    sentinels, ``counts``, ``t``, ``p``, ``p_greater``, ``paper``) plus ``n_dropped_time``,
    ``n_incomplete``, ``per_method`` (when the study holds several methods), ``participants``
    and ``judgements`` (every row, with ``kept``)."""
    meta, parts, rows = read_rows(db)
    by_part: dict[int, list] = {}
    for r in rows:
        by_part.setdefault(r["participant"], []).append(r)
    people, kept_rows = [], []
    n_incomplete = 0
    for p in parts:
        mine = by_part.get(p["participant"], [])
        for r in mine:
            r["participant_kind"] = p["kind"]
        complete = len(mine) == p["n_items"]
        if not complete and not include_partial:
            n_incomplete += 1
            for r in mine:
                r["kept"] = False
            continue
        sentinels = [r["answer"] for r in mine if r["kind"] == "sentinel"]
        times = [r["response_ms"] for r in mine if r["response_ms"] is not None]
        median = float(statistics.median(times)) if times else None
        simulated = p["kind"] == "simulated"
        ok_sentinels = passes_sentinels(sentinels)
        ok_time = simulated or (median is not None and median >= float(min_median_ms)) or float(min_median_ms) <= 0
        kept = bool(mine) and ok_sentinels and ok_time
        scores = [r["score"] for r in mine if r["kind"] == "pair"]
        people.append({"participant": p["participant"], "kind": p["kind"], "kept": kept, "complete": complete,
                       "passed_sentinels": ok_sentinels, "fast": not ok_time, "sentinel_answers": sentinels,
                       "median_response_ms": median, "n_judgements": len(scores),
                       "mean_score": (sum(scores) / len(scores)) if scores else None,
                       **({"note": p["note"]} if p["note"] else {})})
        for r in mine:
            r["kept"] = kept
        if kept:
            kept_rows += [r for r in mine if r["kind"] == "pair"]
    st = preference_stats([r["score"] for r in kept_rows])
    methods = list(meta["methods"])
    out = {
        "mean": st["mean"], "se": st["se"], "n_judgements": st["n_judgements"],
        "n_participants": len(people),
        "n_kept": sum(p["kept"] for p in people),
        "n_dropped": sum(not p["passed_sentinels"] for p in people),
        "n_dropped_time": sum(p["passed_sentinels"] and p["fast"] for p in people),
        "n_incomplete": n_incomplete,
        "n_simulated": sum(p["kind"] == "simulated" for p in people),
        "counts": st["counts"], "t": st["t"], "p": st["p"], "p_greater": st["p_greater"],
        "methods": methods, "n_pairs": int(meta["n_pairs"]), "n_sentinels": int(meta["n_sentinels"]),
        "sentinel_rule": "tie", "min_median_ms": float(min_median_ms), "include_partial": bool(include_partial),
        "db": str(Path(db).resolve()), "results": meta.get("results"), "results_sha256": meta.get("results_sha256"),
        "per_method": None,
        "participants": people,
        "paper": PAPER_STUDY,
    }
    if len(methods) > 1:
        out["per_method"] = {m: preference_stats([r["score"] for r in kept_rows if r["method"] == m])
                             for m in methods}
    out["judgements"] = rows
    return out


def format_analysis(res: Mapping) -> str:
    """The simulated study's paragraph for the web study, then who was left out and, with several
    methods, one line per method."""
    lines = [format_study(res)]
    extra = []
    if res["n_dropped_time"]:
        extra.append(f"{res['n_dropped_time']} on response time (median under {res['min_median_ms'] / 1000:g} s)")
    if res["n_incomplete"]:
        extra.append(f"{res['n_incomplete']} who have not finished (not counted)")
    if extra:
        lines.append("also left out: " + "; ".join(extra))
    if res["n_simulated"]:
        lines.append(f"{res['n_simulated']} of the {res['n_participants']} participants are simulated (panel raters; "
                     "exempt from the response-time filter)")
    for m, st in (res.get("per_method") or {}).items():
        se = f" ± {st['se']:.3f}" if st["se"] is not None else ""
        t = f", t = {st['t']:.2f}, p = {st['p']:.2g}" if st["t"] is not None else ""
        mean = f"{st['mean']:.3f}" if st["mean"] is not None else "n/a"
        lines.append(f"  {m}: {mean}{se} over {st['n_judgements']} judgements{t}")
    return "\n".join(lines)


def judgements_csv(res: Mapping) -> str:
    """Every judgement as CSV (:data:`CSV_COLUMNS`), with whether its participant was kept."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in res["judgements"]:
        row = {**r, "kept": int(bool(r.get("kept")))}
        w.writerow(["" if row.get(c) is None else row[c] for c in CSV_COLUMNS])
    return buf.getvalue()


__all__ = ["analyze", "format_analysis", "judgements_csv", "PAPER_MIN_MEDIAN_MS", "CSV_COLUMNS"]
