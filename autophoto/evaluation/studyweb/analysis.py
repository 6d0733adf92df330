"""The web study's statistics, those of the simulated study (one code path:
:func:`autophoto.evaluation.study.preference_stats`, :func:`~autophoto.evaluation.study.passes_sentinels`).

A participant counts once every item is answered (``include_partial`` counts the others too).
It is kept when it answered 'tie' on every sentinel (the paper's first filter) and, for a person,
when its median response time is at least ``min_median_ms`` (the paper's second filter: more than
1 s per judgement, median); simulated participants have no reaction time and are exempt (as in
the simulated study, which has no analogue of that filter). The preference score of the kept
participants' judgements (1 captured / 0.5 tie / 0 initial), its standard error and a one-sample
t-test against 0.5, overall and per method when the study holds several.

Each participant who finished has a completion code (shown on their last page):
:func:`completion_codes` lists them with whether each was kept, :func:`find_code` finds the one
a participant reports (``autophoto study analyze --codes`` / ``--code XXXX``).
"""

from __future__ import annotations

import csv
import io
import statistics
from collections.abc import Mapping
from pathlib import Path

from ..study import PAPER_STUDY, format_study, passes_sentinels, preference_stats
from .store import normalize_code, read_rows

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
                       "code": p["code"] if complete else None,
                       "completed_at": p["completed_at"] or (mine[-1]["answered_at"] if complete and mine else None),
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
    if not res["n_participants"]:
        started = f" ({res['n_incomplete']} started, none has finished)" if res["n_incomplete"] else ""
        return f"no participants yet{started}: nothing to analyse"
    if not res["n_judgements"]:
        why = [f"{res['n_dropped']} failed the sentinels"] if res["n_dropped"] else []
        why += [f"{res['n_dropped_time']} answered too fast"] if res["n_dropped_time"] else []
        lines = [f"no judgements kept from the {res['n_participants']} participants ({'; '.join(why)})"]
    else:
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


def _status(p: Mapping) -> str:
    if p["kept"]:
        return "kept"
    return "dropped (sentinels)" if not p["passed_sentinels"] else "dropped (response time)" if p["fast"] else "dropped"


def completion_codes(res: Mapping) -> list[dict]:
    """Every participant who finished: ``{"code", "participant", "kind", "completed_at", "status"}``
    (``status``: kept, or dropped and why), in the order they joined."""
    return [{"code": p["code"], "participant": p["participant"], "kind": p["kind"], "completed_at": p["completed_at"],
             "status": _status(p)} for p in res["participants"] if p.get("code")]


def find_code(res: Mapping, code: str) -> dict | None:
    """The finished participant whose completion code is ``code`` (case, spaces and dashes
    ignored), as :func:`completion_codes` gives it, or None."""
    want = normalize_code(code)
    return next((c for c in completion_codes(res) if normalize_code(c["code"]) == want), None)


def format_codes(codes) -> str:
    """One line per completion code: code, participant, kind, when, kept or dropped."""
    if not codes:
        return "no completion codes yet: no participant has finished"
    return "\n".join(f"{c['code']}  participant {c['participant']} ({c['kind']})  finished "
                     f"{c['completed_at'] or '?'}  {c['status']}" for c in codes)


def judgements_csv(res: Mapping) -> str:
    """Every judgement as CSV (:data:`CSV_COLUMNS`), with whether its participant was kept."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in res["judgements"]:
        row = {**r, "kept": int(bool(r.get("kept")))}
        w.writerow(["" if row.get(c) is None else row[c] for c in CSV_COLUMNS])
    return buf.getvalue()


__all__ = ["analyze", "format_analysis", "judgements_csv", "completion_codes", "find_code", "format_codes", "PAPER_MIN_MEDIAN_MS", "CSV_COLUMNS"]
