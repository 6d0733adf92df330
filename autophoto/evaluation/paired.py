"""Paired comparison of runs evaluated from the same starts: which lever matters.

Two agents evaluated with the same protocol (same scenes, start seed and episodes a scene) face
the same start states, episode by episode. The difference of their success rates is best
measured on those pairs: the standard error of the mean per-episode difference is smaller than
the two binomial errors combined, because the hard starts are hard for both. World 2's
agent's training budget was chosen this way on apartments/val:

    rows = compare({"400k": load_results("a.json"), "460k": load_results("b.json")})
    print(compare_markdown(rows))

or ``autophoto compare a.json b.json --names 400k,460k``. The first run is the base; every row
gives its own success ± binomial SE, the paired difference to the base ± its SE, the median and
mean episode length, how far its failures ended below tau (median of phi(s_T) - tau) and its
forced-capture rate. Runs whose starts differ are refused: a comparison of different episodes is
not paired.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import InputError

#: what an episode record needs for a paired comparison
NEED = ("scene", "episode", "start_pose", "success", "steps", "final_score", "tau", "forced_capture")


def _episodes(results: Mapping, method: str, name: str) -> list[Mapping]:
    eps = (results.get("episodes") or {}).get(method) if isinstance(results, Mapping) else None
    if not isinstance(eps, list) or not eps:
        have = ", ".join(sorted((results.get("episodes") or {}) if isinstance(results, Mapping) else ())) or "none"
        raise InputError(f"{name}: no episodes of method {method!r} (methods there: {have}); give --method")
    for i, r in enumerate(eps):
        bad = [k for k in NEED if not isinstance(r, Mapping) or k not in r]
        if bad:
            raise InputError(f"{name}: episode {i} of {method!r} lacks {', '.join(bad)}; give files written by "
                             "`autophoto evaluate --json`")
    return eps


def _key(r: Mapping) -> tuple:
    return (str(r["scene"]), int(r["episode"]))


def compare(runs: Mapping[str, Mapping], method: str = "autophoto") -> list[dict]:
    """One row per run of ``runs`` (``{name: evaluate results}``, the first is the base), in order:
    ``name, n, success, success_se, diff, diff_se, median_steps, mean_steps, failure_gap,
    forced_capture_rate`` (rates as fractions; ``failure_gap``: the median of phi(s_T) - tau over
    the failed episodes, None without failures). Raises ``ValueError`` when a run's episodes are
    not the base's (another scene, episode or start pose)."""
    if len(runs) < 1:
        raise InputError("compare needs at least one run")
    names = list(runs)
    eps = {n: _episodes(runs[n], method, n) for n in names}
    base = {_key(r): r for r in eps[names[0]]}
    rows = []
    for n in names:
        mine = {_key(r): r for r in eps[n]}
        if set(mine) != set(base):
            only = sorted(set(mine) ^ set(base))[:3]
            raise InputError(f"{n} and {names[0]} were not evaluated on the same episodes (e.g. "
                             f"{', '.join(f'{s} #{e}' for s, e in only)}); evaluate both with the same "
                             "--split, --episodes-per-scene and --seed")
        moved = [k for k in base if [round(float(v), 6) for v in mine[k]["start_pose"]]
                 != [round(float(v), 6) for v in base[k]["start_pose"]]]
        if moved:
            raise InputError(f"{n} and {names[0]} started {moved[0][0]} #{moved[0][1]} from different poses "
                             f"({len(moved)} episodes differ): the runs are not paired")
        keys = sorted(base)
        s = np.array([float(bool(mine[k]["success"])) for k in keys])
        d = s - np.array([float(bool(base[k]["success"])) for k in keys])
        gap = [float(mine[k]["final_score"]) - float(mine[k]["tau"]) for k in keys if not mine[k]["success"]]
        steps = [int(mine[k]["steps"]) for k in keys]
        p = float(s.mean())
        rows.append({"name": n, "n": len(keys), "success": p, "success_se": math.sqrt(p * (1 - p) / len(keys)),
                     "diff": float(d.mean()),
                     "diff_se": float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else 0.0,
                     "median_steps": float(np.median(steps)), "mean_steps": float(np.mean(steps)),
                     "failure_gap": float(np.median(gap)) if gap else None,
                     "forced_capture_rate": float(np.mean([bool(mine[k]["forced_capture"]) for k in keys]))})
    return rows


def compare_markdown(rows: list[dict]) -> str:
    """The rows of :func:`compare` as a markdown table (percentages)."""
    base = rows[0]["name"] if rows else ""
    out = [f"| run | N | success (%) | paired difference vs {base} (points) | median / mean steps "
           "| failures: median phi - tau | forced captures (%) |",
           "|:---|:---:|:---:|:---:|:---:|:---:|:---:|"]
    for r in rows:
        gap = "-" if r["failure_gap"] is None else f"{r['failure_gap']:.2f}"
        diff = "base" if r["name"] == base else f"{100 * r['diff']:+.1f} ± {100 * r['diff_se']:.1f}"
        out.append(f"| {r['name']} | {r['n']} | {100 * r['success']:.1f} ± {100 * r['success_se']:.1f} | {diff} "
                   f"| {r['median_steps']:.0f} / {r['mean_steps']:.1f} | {gap} "
                   f"| {100 * r['forced_capture_rate']:.1f} |")
    return "\n".join(out)


def read_runs(files, names=None, method: str = "autophoto") -> tuple[dict, str]:
    """``({name: results}, method)``: the ``autophoto evaluate --json`` files to compare (the first
    the base), each holding ``method`` (canonical name returned), named by ``names`` (default: the
    files' stems). A file given twice, or names that do not match the files one to one, are refused."""
    from .names import canonical_method
    from .results import read_results

    seen: dict = {}
    for f in files:  # the same file twice compares a run with itself
        key = Path(f).resolve()
        if key in seen:
            raise InputError(f"{f} is given twice (also as {seen[key]}): compare pairs different runs of one "
                             "protocol, the first the base; give each results file once")
        seen[key] = f
    names = list(names) if names else [Path(f).stem for f in files]
    if len(names) != len(files) or len(set(names)) != len(names):
        raise InputError(f"--names gives {len(names)} distinct name(s) for {len(files)} results file(s); give "
                         "one name a file, comma-separated and all different")
    method = canonical_method(method)
    return {n: read_results(f, [method]) for n, f in zip(names, files)}, method
