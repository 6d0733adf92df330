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

:func:`behaviour` says *how* each group's episodes went, beyond success: how far the camera
ended from its start, how often it captured from the start spot itself, how often it ended in
another room than it started in (the paper's "emergent navigation" through doors), how its
heading changed and what share of its moves were turns
(``autophoto breakdown ... --behaviour``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..constants import ACTION_NAMES, ACTION_YAW_DEG
from ..errors import InputError
from .protocol import move_counts, summarize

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


#: a final position within this of the start (m) is the start spot (moves are 0.25 m)
START_SPOT_M = 0.01
#: the moves that turn the camera in place
TURNS = tuple(n for n, yaw in zip(ACTION_NAMES, ACTION_YAW_DEG) if yaw)


def scene_rooms(scene_keys: Sequence):
    """``{scene name: room_at(x, y)}``: the room a position of each scene lies in."""
    from ..world.navigation import Navigator
    from ..world.scenes import make_scene

    return {f"{f}/{int(s)}": Navigator(make_scene(str(f), int(s))).room_at for f, s in scene_keys}


def episode_behaviour(record: Mapping, room_at=None) -> dict:
    """One episode's ``distance_m`` (start to final position), ``start_spot`` (it ended where it
    began, within :data:`START_SPOT_M`), ``heading_change_deg`` (0-180) and, given the scene's
    ``room_at``, ``changed_room`` (it ended in another room than its start's)."""
    (x0, y0, a0), (x1, y1, a1) = record["start_pose"][:3], record["final_pose"][:3]
    d = math.dist((x0, y0), (x1, y1))
    out = {"distance_m": d, "start_spot": d <= START_SPOT_M, "heading_change_deg": abs((a1 - a0 + 180) % 360 - 180)}
    if room_at is not None:
        out["changed_room"] = room_at(x0, y0) != room_at(x1, y1)
    return out


def behaviour(results: Mapping, by=("family",), methods: Sequence[str] | None = None,
              rooms: Mapping | None = None) -> list[dict]:
    """:func:`breakdown`'s rows with how the episodes went: ``median_distance_m`` and
    ``mean_distance_m``, ``start_spot_rate`` (captured from the start spot itself),
    ``changed_room_rate`` (ended in another room than it started in), ``same_heading_rate``
    (captured facing the start's heading), ``median_heading_change_deg``, and ``turn_share`` (the
    share of moves that were turns; None without trajectories). ``rooms`` (from
    :func:`scene_rooms`) is computed from the results' scenes when not given."""
    rows = breakdown(results, by=by, methods=methods)
    keys = _parse_by(by)
    episodes = results["episodes"]
    scenes = sorted({(r["family"], int(r["scene_seed"])) for m in {row["method"] for row in rows}
                     for r in episodes[m]})
    if rooms is None:
        rooms = scene_rooms(scenes)
    looks = scene_looks(scenes) if any(k != "scene" for k in keys) else {}
    for row in rows:
        group = [r for r in episodes[row["method"]]
                 if all(({"scene": r["scene"], **looks.get(r["scene"], {})})[k] == row[k] for k in keys)]
        b = [episode_behaviour(r, rooms[r["scene"]]) for r in group]
        dist = np.array([e["distance_m"] for e in b])
        heading = np.array([e["heading_change_deg"] for e in b])
        row.update(median_distance_m=float(np.median(dist)), start_spot_rate=float(np.mean([e["start_spot"] for e in b])),
                   changed_room_rate=float(np.mean([e["changed_room"] for e in b])),
                   same_heading_rate=float(np.mean(heading == 0)), median_heading_change_deg=float(np.median(heading)))
        if all(r.get("trajectory") for r in group):
            moves = move_counts(group)
            n = sum(moves.values())
            row["turn_share"] = sum(moves[t] for t in TURNS) / n if n else 0.0
        else:
            row["turn_share"] = None
    return rows


def behaviour_markdown(rows: Sequence[Mapping], by=None) -> str:
    """A markdown table of :func:`behaviour`'s rows: success against tau and against the
    scene-wide threshold, distance from the start, captures from the start spot, room changes,
    unchanged headings and the share of turns."""
    if not rows:
        return "(no episodes)"
    keys = _parse_by(by) if by is not None else tuple(k for k in LOOK_KEYS + ("scene",) if k in rows[0])

    def pct(v):
        return "-" if v is None else f"{100 * v:.1f}"

    head = ["method", *keys, "N", "success (%)", "success, scene-wide tau (%)", "median distance (m)",
            "from the start spot (%)", "another room (%)", "same heading (%)", "turns (% of moves)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join([":---"] * (len(keys) + 1) + [":---:"] * 8) + "|"]
    for r in rows:
        cells = [str(r["method"]), *(str(r[k]) for k in keys), str(r["n"]), pct(r["success_rate"]),
                 pct(r.get("success_scene_rate")), f"{r['median_distance_m']:.2f}", pct(r["start_spot_rate"]),
                 pct(r["changed_room_rate"]), pct(r["same_heading_rate"]), pct(r["turn_share"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
