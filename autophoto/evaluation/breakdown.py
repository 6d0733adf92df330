"""Table II broken down by what the homes look like: success and forced captures per mood.

Does the agent depend on a scene's absolute score level (an agent that never chooses CAPTURE
in night-lit lofts would show here)? :func:`breakdown` regroups the episodes of a Table II
results JSON (what :func:`autophoto.evaluation.protocol.evaluate` returns) by the scenes' looks
(family, lighting mood, palette, sparse furnishing), regenerating each scene once from its seed,
and summarises every group with the protocol's own
:func:`~autophoto.evaluation.protocol.summarize` (success ± binomial SE, forced-capture rate,
median steps...):

    res = load_results("runs/eval/table2.json")
    rows = breakdown(res, by=("family", "mood"))
    print(breakdown_markdown(rows))

or ``autophoto breakdown --results runs/eval/table2.json --by family,mood``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..errors import InputError
from .protocol import summarize

#: the look keys a breakdown can group by (besides ``scene`` itself)
LOOK_KEYS = ("family", "mood", "palette", "sparse")


def scene_looks(scene_keys: Sequence) -> dict[str, dict]:
    """``{scene name: {family, mood, palette, sparse}}`` of ``[(family, seed)]``."""
    from ..world.scenes import make_scene

    out = {}
    for family, seed in scene_keys:
        sc = make_scene(str(family), int(seed))
        out[f"{family}/{int(seed)}"] = {"family": sc.family, "mood": sc.mood,
                                        "palette": sc.palette, "sparse": bool(sc.sparse)}
    return out


def _parse_by(by) -> tuple[str, ...]:
    keys = (by,) if isinstance(by, str) else tuple(by)
    keys = tuple(k.strip() for part in keys for k in part.split(",") if k.strip())
    bad = [k for k in keys if k not in LOOK_KEYS + ("scene",)]
    if not keys or bad:
        raise InputError(f"cannot group by {', '.join(bad) or 'nothing'}; group by one or more of "
                         f"{', '.join(LOOK_KEYS + ('scene',))} (e.g. by='family,mood')")
    return keys


def breakdown(results: Mapping, by=("family", "mood"), methods: Sequence[str] | None = None,
              looks: Mapping[str, Mapping] | None = None) -> list[dict]:
    """One row per (method, group): the group's values under ``by``, the number of scenes, and
    :func:`~autophoto.evaluation.protocol.summarize` of its episodes. ``looks`` (from
    :func:`scene_looks`) is computed from the results' scenes when not given. Rows come
    in the results' method order, then by group."""
    keys = _parse_by(by)
    episodes = results.get("episodes")
    if not isinstance(episodes, Mapping) or not episodes:
        raise InputError("these results hold no episodes: give the JSON that `autophoto evaluate --json` wrote")
    names = list(methods) if methods is not None else list(episodes)
    unknown = [m for m in names if m not in episodes]
    if unknown:
        raise InputError(f"no episodes of {', '.join(unknown)} in these results; they hold {', '.join(episodes)}")
    if looks is None:
        scenes = [tuple(k) for k in (results.get("config") or {}).get("scenes", ())]
        if not scenes:
            scenes = sorted({(r["family"], int(r["scene_seed"])) for m in names for r in episodes[m]})
        looks = scene_looks(scenes)
    rows = []
    for m in names:
        groups: dict[tuple, list] = {}
        scenes_in: dict[tuple, set] = {}
        for r in episodes[m]:
            look = {"scene": r["scene"], **looks[r["scene"]]}
            g = tuple(look[k] for k in keys)
            groups.setdefault(g, []).append(r)
            scenes_in.setdefault(g, set()).add(r["scene"])
        for g in sorted(groups, key=lambda t: tuple(str(v) for v in t)):
            rows.append({"method": m, **dict(zip(keys, g)), "scenes": len(scenes_in[g]), **summarize(groups[g])})
    return rows


def breakdown_markdown(rows: Sequence[Mapping], by=None) -> str:
    """A markdown table of :func:`breakdown`'s rows: the group, scenes, N, success ± SE (%),
    forced-capture rate (%) and median steps."""
    if not rows:
        return "(no episodes)"
    keys = _parse_by(by) if by is not None else tuple(k for k in LOOK_KEYS + ("scene",) if k in rows[0])
    head = ["method", *keys, "scenes", "N", "success (%)", "forced capture (%)", "median steps"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join([":---"] * (len(keys) + 1) + [":---:"] * 5) + "|"]
    for r in rows:
        cells = [str(r["method"]), *(str(r[k]) for k in keys), str(r["scenes"]), str(r["n"]),
                 f"{100 * r['success_rate']:.1f} ± {100 * r['success_se']:.1f}",
                 f"{100 * r['forced_capture_rate']:.1f}", f"{r['median_steps']:g}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
