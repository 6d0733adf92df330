"""The evaluation protocol of Table II (paper Sec. 6.2, 7; REFERENCE.md "Evaluation protocol").

Every method photographs the SAME seeded start poses of every unseen scene (paper: 100 per
scene, 20 Gibson and 18 Replica scenes; here ``apartments/test`` and ``lofts/test``), in
``AutoPhotoEnv(mode='eval')``: no start re-sampling, CAPTURE forced at the 100th action.
Success is ``phi(s_T) > tau`` with tau the local threshold of the start position; the
paper's +- is the binomial standard error ``sqrt(p (1 - p) / N)``.

One :class:`~autophoto.env.vector.BatchedAutoPhotoVecEnv` per scene is shared by all
methods, so they share its pose-keyed view cache (a view is rendered and scored once, and
every method sees exactly the same scores). A method is

* a *baseline*, ``method.run_episode(env, budget, rng) -> info`` (see
  :mod:`autophoto.agents.common`): run episode by episode in ``vec.envs[0]`` with a fresh
  :class:`~autophoto.agents.common.Budget` and one seeded rng per (method, scene);
* or a *learned agent* with ``method.run_vec(vec, starts) -> [info]``, which runs the start
  states itself on all sub-environments in parallel (its own CAPTURE decides; no budget).

A method may carry ``env_kwargs`` (e.g. ``{'features': 'last'}`` or ``{'n_actions': 5}``
for the ablations): it then gets its own vector env at each scene.

Results are plain JSON (see :func:`evaluate`); the same inputs and seed give byte-identical
JSON on one machine (no timestamps), and a checkpoint lets an interrupted run resume, with
byte-identical JSON too. For that the vector envs score each view in a forward pass of its own
(:class:`PerViewScorer`): a batched forward's float sums depend on the batch size in the last
bits (measured: up to 2.4e-7 on a score), and which views share a batch depends on which
methods ran before at that scene (the shared view cache), so a resumed run would differ.
"""

from __future__ import annotations

import dataclasses
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import cards
from ..agents.common import check_scorer
from ..constants import (
    ACTION_NAMES,
    ACTION_YAW_DEG,
    BASELINE_BUDGET_STEPS,
    CAPTURE_ACTION,
    EVAL_EPISODES_PER_SCENE,
    MAX_EPISODE_ACTIONS,
    MAX_SEED,
    VIEW_BANK_SIZE,
)
from ..env.config import EnvConfig
from ..env.ranges import SEED
from ..errors import InputError, InputTypeError, MissingFileError
from ..paths import BANK_CACHE, PACKAGE_DIR, shipped
from ..runs import check_config, config_diff, write_text
from ..versions import versions
from .names import (  # noqa: F401  (re-exported: the names' old home)
    FAMILY_LABELS,
    FAMILY_ORDER,
    METHOD_LABELS,
    METHOD_ORDER,
    PAPER_TABLE_II,
    RULE_SEP,
    canonical_method,
    family_sort_key,
    method_label,
    method_sort_key,
    split_rule,
)
from .results import PROTOCOL  # the results schema (evaluation.results holds the results' model)

CHECKPOINT_FORMAT = "autophoto-eval-checkpoint-v1"
MAX_START_STATES = 10_000  # most seeded starts per scene (capture --start, --episodes-per-scene; paper: 100)

# Keys of the config that must agree to resume a checkpoint (and, except 'scenes', to merge).
MATCH_KEYS = ("protocol", "scenes", "episodes_per_scene", "seed", "budget_rule", "budget_limit", "scorer_hash",
              "bank_size", "size", "env_kwargs")
# ... and, to resume, how views were scored: blocks scored in batches (before PerViewScorer)
# differ in the last bits, so they are not mixed with per-view ones.
SCORING = "per-view"
RESUME_KEYS = MATCH_KEYS + ("scoring",)
# EnvConfig fields the protocol sets itself (the scene, mode 'eval', the bank folder) or records
# under their own keys (bank_size, size); every other setting is recorded in 'env_kwargs'
PROTOCOL_ENV_OWN = ("split", "scenes", "mode", "bank_cache", "progress", "bank_size", "size")
PROTOCOL_ENV_REFUSED = ("split", "scenes", "mode")


def env_config(config: Mapping, scene=None, bank_cache=BANK_CACHE, method_kwargs: Mapping | None = None):
    """The :class:`~autophoto.env.config.EnvConfig` of a protocol ``config`` (what
    :func:`evaluate` records as ``results['config']``: ``bank_size``, ``size`` and the other
    environment settings in ``env_kwargs``) at ``scene``: mode 'eval', ``bank_cache``, and a
    method's own ``method_kwargs`` (its ``env_kwargs``: EnvConfig settings, see
    :mod:`autophoto.env.settings`) on top."""
    from ..env import settings
    from ..env.config import EnvConfig

    base = EnvConfig(mode="eval", bank_cache=bank_cache, bank_size=int(config["bank_size"]), size=int(config["size"]))
    cfg = settings.apply(base, {**dict(config.get("env_kwargs") or {}), **dict(method_kwargs or {})})
    return cfg.replace(scenes=(tuple(scene),)) if scene is not None else cfg


def protocol_env(bank_cache=BANK_CACHE, bank_size: int = VIEW_BANK_SIZE, size: int = 128,
                 env_kwargs: Mapping | None = None):
    """``(EnvConfig, recorded env_kwargs)``: the protocol's base environment from
    :func:`evaluate`'s arguments (``env_kwargs``: EnvConfig settings; the scenes and the mode are
    the protocol's, so ``split``, ``scenes`` and ``mode`` are refused), and the settings its
    results record (the changes from EnvConfig's defaults, less ``bank_size`` and ``size``, which
    they record by name). Raises ValueError for a bad setting."""
    from ..env import settings
    from ..env.config import EnvConfig

    env_kwargs = dict(env_kwargs or {})
    fixed = sorted(set(env_kwargs) & set(PROTOCOL_ENV_REFUSED))
    if fixed:
        raise InputError(f"the environment setting(s) {', '.join(fixed)} are the protocol's own (--env.*, env_kwargs): "
                         "it runs every method in mode 'eval' on its scenes; give those with --split or --family "
                         "and --seeds (scenes=...)")
    base = EnvConfig(mode="eval", bank_cache=bank_cache, bank_size=int(bank_size), size=int(size))
    env = settings.apply(base, env_kwargs)
    return env, settings.changes(env, exclude=PROTOCOL_ENV_OWN)


def combine_budget_rules(by_rule: Mapping[str, Mapping]) -> dict:
    """One results dict from runs of the same scenes under different budget rules (e.g.
    ``{'moves': res_a, 'actions': res_b}``): the first run's methods keep their names, the
    others' get ``@rule`` (learned agents, which ignore the budget, should be in the first
    run only). ``config['budget_rules']`` lists the rules in order."""
    rules = list(by_rule)
    if not rules:
        raise InputError("no results to combine")
    first = by_rule[rules[0]]
    out = {"config": {**first["config"], "budget_rules": rules}, "versions": first.get("versions", {}),
           "methods": {}, "episodes": {}}
    for k, rule in enumerate(rules):
        res = by_rule[rule]
        if res["config"].get("budget_rule") != rule:
            raise InputError(f"results given as {rule!r} were run with budget rule {res['config'].get('budget_rule')!r}")
        if res["config"]["scenes"] != first["config"]["scenes"]:
            raise InputError("results of different scenes cannot be combined by budget rule; use merge_results")
        for m in res["methods"]:
            name = m if k == 0 else f"{m}{RULE_SEP}{rule}"
            out["methods"][name] = res["methods"][m]
            out["episodes"][name] = res["episodes"][m]
    return out


# ------------------------------------------------------------------------------ scenes and starts
def scene_name(key) -> str:
    return f"{key[0]}/{int(key[1])}"


def _parse_scene(text: str) -> list[tuple[str, int]]:
    from ..world.scenes import split_scenes

    return split_scenes(text)


def scene_keys(scenes) -> list[tuple[str, int]]:
    """``[(family, seed)]`` from a split name, 'family/seeds' strings or (family, seed) pairs."""
    if isinstance(scenes, str):
        out = _parse_scene(scenes)
    else:
        out = []
        for s in scenes:
            out.extend(_parse_scene(s) if isinstance(s, str) else [(str(s[0]), int(s[1]))])
    if not out:
        raise InputError("no scenes to evaluate")
    if len(set(out)) != len(out):
        raise InputError(f"duplicate scenes in {out}")
    return out


def start_states(scene_key, n: int, seed: int = 0) -> list[dict]:
    """``n`` seeded start states ``{'scene': (family, seed), 'pose': Pose}`` of one scene:
    uniformly random navigable poses with random headings (no re-sampling, paper Sec. 6.2),
    drawn with ``default_rng([seed, family index, scene seed])``: the same for every method."""
    from ..world.navigation import Navigator
    from ..world.scenes import FAMILIES, make_scene

    family, s = str(scene_key[0]), int(scene_key[1])
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"n must be a positive integer, got {n!r}")
    if n > MAX_START_STATES:
        raise InputError(f"at most {MAX_START_STATES} start states per scene, asked for {n}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise InputError(f"seed must be an integer in [0, {MAX_SEED}], got {seed!r}")
    nav = Navigator(make_scene(family, s))
    rng = np.random.default_rng([int(seed), FAMILIES.index(family), s])
    return [{"scene": (family, s), "pose": nav.sample_pose(rng)} for _ in range(int(n))]


# ------------------------------------------------------------------------------ records and summaries
def _pose_list(p) -> list:
    x, y, yaw = (p.x, p.y, p.yaw_deg) if hasattr(p, "yaw_deg") else p
    return [float(x), float(y), int(round(float(yaw)))]


def episode_record(info: Mapping, start: Mapping, episode: int, method: str = "?") -> dict:
    """The JSON record of one episode from the env's final ``info`` (trajectory as [x, y, yaw])."""
    if "final_pose" not in info:
        raise RuntimeError(f"method {method!r} returned an info without 'final_pose': an episode must end with "
                           "CAPTURE (the env's final info)")
    family, s = start["scene"]
    sp = _pose_list(info["start_pose"])
    if sp != _pose_list(start["pose"]):
        raise RuntimeError(f"method {method!r}, episode {episode} of {family}/{s} started at {sp}, not at the "
                           f"protocol's start {_pose_list(start['pose'])}: do not reset with a seed, and consume "
                           "the start states in order")
    return {
        "scene": f"{family}/{int(s)}", "family": str(family), "scene_seed": int(s), "episode": int(episode),
        "start_pose": sp, "final_pose": _pose_list(info["final_pose"]),
        "start_score": float(info["start_score"]), "final_score": float(info["final_score"]),
        "tau": float(info["tau"]), "success": bool(info["success"]),
        "better_than_init": bool(info["better_than_init"]), "steps": int(info["steps"]),
        "probes": int(info.get("probes", 0)), "collisions": int(info.get("collisions", 0)),
        "forced_capture": bool(info.get("forced_capture", False)),
        **({"scene_tau": float(info["scene_tau"]), "success_scene": bool(info["success_scene"])}
           if "scene_tau" in info else {}),
        "trajectory": [_pose_list(p) for p in info.get("trajectory", ())],
    }


def summarize(records: Sequence[Mapping]) -> dict:
    """Success rate and its binomial standard error ``sqrt(p (1 - p) / N)``, the
    better-than-initial rate, median / mean steps (the final CAPTURE counts as a step),
    mean score gain (final - start), mean collisions and probes, forced-capture rate, N; where
    the captures are: the mean straight-line distance from the start (m), the mean number of
    distinct headings the camera faced in an episode (``mean_headings``: how much of the room
    around it an agent looked at; None where a record has no trajectory) and the success rate
    against the scene-wide threshold (mean + std of the whole bank; None for records made
    before it was recorded, see :func:`add_scene_wide`). With no records every statistic is None."""
    n = len(records)
    keys = ("success_rate", "success_se", "better_than_init_rate", "median_steps", "mean_steps", "mean_score_gain",
            "mean_start_score", "mean_final_score", "mean_collisions", "mean_probes", "forced_capture_rate",
            "mean_distance_m", "mean_headings", "success_scene_rate", "success_scene_se")
    if n == 0:
        return {"n": 0, **{k: None for k in keys}}

    def col(k, default=0):
        return np.array([float(r.get(k, default)) for r in records], dtype=np.float64)

    p = float(col("success").mean())
    steps = col("steps")
    start, final = col("start_score"), col("final_score")
    return {
        "n": n,
        "success_rate": p,
        "success_se": math.sqrt(p * (1.0 - p) / n),
        "better_than_init_rate": float(col("better_than_init").mean()),
        "median_steps": float(np.median(steps)),
        "mean_steps": float(steps.mean()),
        "mean_score_gain": float((final - start).mean()),
        "mean_start_score": float(start.mean()),
        "mean_final_score": float(final.mean()),
        "mean_collisions": float(col("collisions").mean()),
        "mean_probes": float(col("probes").mean()),
        "forced_capture_rate": float(col("forced_capture").mean()),
        "mean_distance_m": (float(np.mean([math.dist(r["start_pose"][:2], r["final_pose"][:2]) for r in records]))
                            if all("start_pose" in r and "final_pose" in r for r in records) else None),
        "mean_headings": (float(np.mean([len({int(round(p[2])) % 360 for p in r["trajectory"]}) for r in records]))
                          if all(r.get("trajectory") for r in records) else None),
        **_scene_wide(records),
    }


#: what :func:`move_counts` counts: every move action by name (CAPTURE is not a move), and
#: "blocked" for a move a collision stopped (the pose does not change, so which move it was is lost)
MOVE_KINDS = (*(n for i, n in enumerate(ACTION_NAMES) if i != CAPTURE_ACTION), "blocked")


def move_counts(records: Sequence[Mapping]) -> dict:
    """How often each move appears in the records' trajectories (:data:`MOVE_KINDS`), read back
    from consecutive poses: a change of heading is the turn of that size (left: positive yaw),
    a change of position is forward or backward along the heading, no change is a blocked move.
    The final CAPTURE is not counted. E.g. the share of right turns says whether an agent spins
    in place; forward and backward whether it walks."""
    turns = {int(d): ACTION_NAMES[i] for i, d in enumerate(ACTION_YAW_DEG) if d}
    out = dict.fromkeys(MOVE_KINDS, 0)
    for r in records:
        traj = r.get("trajectory") or ()
        for (x0, y0, a0), (x1, y1, a1) in zip(traj, traj[1:]):
            turn = (int(a1) - int(a0) + 180) % 360 - 180
            if turn:
                if turn not in turns:
                    raise InputError(f"{r.get('scene', '?')} episode {r.get('episode', '?')}: a heading change of "
                                     f"{turn} degrees is no action's")
                out[turns[turn]] += 1
            elif (x1, y1) == (x0, y0):
                out["blocked"] += 1
            else:
                ahead = (x1 - x0) * math.cos(math.radians(a0)) + (y1 - y0) * math.sin(math.radians(a0))
                out["forward" if ahead > 0 else "backward"] += 1
    return out


def _scene_wide(records: Sequence[Mapping]) -> dict:
    if not all("success_scene" in r for r in records):
        return {"success_scene_rate": None, "success_scene_se": None}
    q = float(np.mean([bool(r["success_scene"]) for r in records]))
    return {"success_scene_rate": q, "success_scene_se": math.sqrt(q * (1.0 - q) / len(records))}


def add_scene_wide(results: Mapping, scene_tau: Mapping[str, float]) -> dict:
    """``results`` with every record's ``scene_tau`` and ``success_scene`` (final score above the
    scene-wide threshold) from ``scene_tau`` (``{'apartments/1000': tau, ...}``: each scene's
    :attr:`~autophoto.env.threshold.ViewBank.scene_tau` under the results' scorer), and the
    summaries recomputed: for results made before the episode records carried them. A scene
    missing from ``scene_tau`` is refused, naming it."""
    missing = sorted({r["scene"] for recs in results["episodes"].values() for r in recs} - set(scene_tau))
    if missing:
        raise InputError(f"no scene-wide threshold for {', '.join(missing)}")
    blocks: dict = {}
    for m, recs in results["episodes"].items():
        for r in recs:
            t = float(scene_tau[r["scene"]])
            blocks.setdefault((r["scene"], m), []).append({**r, "scene_tau": t,
                                                          "success_scene": bool(r["final_score"] > t)})
    cfg = results["config"]
    return _assemble(dict(cfg), dict(results.get("versions", {})), blocks, list(results["episodes"]),
                     [f"{f}/{int(s)}" for f, s in cfg["scenes"]])


CARD_KEYS = ("n", "success_rate", "success_se", "better_than_init_rate", "median_steps", "mean_score_gain",
             "forced_capture_rate")


def card_table2(results: Mapping, method: str, command: str) -> dict:
    """What a shipped artifact's card keeps of an evaluation of ``method``: per family (and
    pooled over all families, ``'all'``) the headline statistics (:data:`CARD_KEYS`), with the
    command, episodes per scene, seed and scorer hash that made them."""
    method = canonical_method(method)
    if method not in results.get("methods", {}):
        raise InputError(f"the results hold no method {method!r} (they have: {', '.join(results.get('methods', {}))})")
    fams = results["methods"][method]["families"]
    block = {fam: {k: s.get(k) for k in CARD_KEYS} for fam, s in sorted(fams.items(), key=lambda kv: family_sort_key(kv[0]))}
    pooled = summarize(results["episodes"][method]) if results.get("episodes", {}).get(method) else None
    if pooled is not None:
        block["all"] = {k: pooled[k] for k in ("n", "success_rate", "success_se")}
    cfg = results.get("config", {})
    out = {"command": command, "episodes_per_scene": cfg.get("episodes_per_scene"), "seed": cfg.get("seed"),
           "scorer_hash": cfg.get("scorer_hash"), method: block}
    if cfg.get("env_kwargs"):  # not the paper's environment (e.g. --env.tau-k 50): the numbers hold there only
        out["env_kwargs"] = dict(cfg["env_kwargs"])
    return out


# The protocol a shipped card's Table II follows: both test splits, at the episodes per scene and
# seed its table2 records (the paper's 100 and seed 0 for a card without one).
STANDARD_SPLITS = ("apartments/test", "lofts/test")


def standard_protocol(card: cards.Card | Mapping, path="card") -> dict:
    """``{"scenes", "episodes_per_scene", "seed", "env_kwargs"}`` of the protocol whose numbers ``card``
    (a :class:`~autophoto.cards.Card`, or its JSON object) keeps (see :data:`STANDARD_SPLITS`)."""
    metrics = card.metrics if isinstance(card, cards.Card) else card.get("metrics")
    t2 = metrics.get("table2") if isinstance(metrics, Mapping) else None
    t2 = t2 if isinstance(t2, Mapping) else {}
    eps, seed = t2.get("episodes_per_scene", EVAL_EPISODES_PER_SCENE), t2.get("seed", 0)
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (eps, seed)):
        raise InputError(f"{path}: metrics.table2 must record integer episodes_per_scene and seed, "
                         f"got {eps!r}, {seed!r}")
    scenes = [list(k) for k in scene_keys(list(STANDARD_SPLITS))]
    return {"scenes": scenes, "episodes_per_scene": eps, "seed": seed, "env_kwargs": {}}


def _protocol_diff(got: Mapping, want: Mapping) -> list[str]:
    out = []
    scenes = sorted(list(s) for s in got.get("scenes") or [])
    if scenes != sorted(want["scenes"]):
        shown = ", ".join(f"{f}/{s}" for f, s in scenes[:3]) + (", ..." if len(scenes) > 3 else "")
        out.append(f"{len(scenes)} scenes ({shown}) instead of the {len(want['scenes'])} of "
                   f"{' + '.join(STANDARD_SPLITS)}")
    for k in ("episodes_per_scene", "seed"):
        if got.get(k) != want[k]:
            out.append(f"{k} {got.get(k)!r} instead of {want[k]!r}")
    if dict(got.get("env_kwargs") or {}) != dict(want.get("env_kwargs") or {}):  # --env.*: not the paper's environment
        out.append(f"environment settings {json.dumps(got.get('env_kwargs') or {}, default=str)} instead of "
                   "the paper's")
    return out


def check_card_record(card_path, config: Mapping, into_package: bool = False,
                      nonstandard: bool = False) -> None:
    """Refuse to record an evaluation of ``config`` (``{'scenes', 'episodes_per_scene', 'seed'}``,
    as in a results config) into ``card_path`` when the card is inside the installed package
    (unless ``into_package``) or the evaluation is not the card's :func:`standard_protocol`
    (unless ``nonstandard``). Raises ``ValueError`` saying which flag would allow it."""
    card_path = Path(card_path)
    if card_path.resolve().is_relative_to(PACKAGE_DIR) and not into_package:
        raise InputError(f"{card_path} is the card of an artifact shipped inside the autophoto package, "
                         "and recording would replace its published numbers; record into the card of your own "
                         "run (--agent / --imitation PATH, its card beside it), or pass --into-package to "
                         "update the shipped card")
    want = standard_protocol(cards.read_card(card_path), card_path)
    diff = _protocol_diff(config, want)
    if diff and not nonstandard:
        raise InputError(f"{card_path} keeps the numbers of the standard protocol "
                         f"({' + '.join(STANDARD_SPLITS)}, {want['episodes_per_scene']} episodes per scene, "
                         f"seed {want['seed']}), but this "
                         f"evaluation has {'; '.join(diff)}; run the standard protocol, or pass "
                         "--record-nonstandard to record it anyway")


def artifact_card(method: str, agent=None, imitation=None) -> Path:
    """The card beside the artifact learned ``method`` is loaded from (``agent`` for
    ``'autophoto'``, ``imitation`` for ``'imitation'``; default: the shipped one), which must exist."""
    mine = agent if canonical_method(method) == "autophoto" else imitation
    path = Path(mine or shipped("agent" if canonical_method(method) == "autophoto" else "imitation"))
    card = cards.card_path(path)
    if not card.exists():
        raise MissingFileError(f"{card}: no card beside {path} to record the metrics in; write one first or drop "
                               "--record-cards")
    return card


def record_targets(methods: Sequence[str], config: Mapping, agent=None, imitation=None,
                   into_package: bool = False, nonstandard: bool = False) -> dict[str, Path]:
    """``{method: card}`` of the learned ``methods`` (see :func:`artifact_card`), each read (a
    broken card is said now, naming the file) and checked by :func:`check_card_record` to accept
    the protocol ``config``: before any evaluation runs."""
    from .methods import is_learned

    targets = {m: artifact_card(m, agent, imitation) for m in methods if is_learned(m)}
    for card in targets.values():
        check_card_record(card, config, into_package=into_package, nonstandard=nonstandard)
    return targets


def record_table2(card, results: Mapping, method: str, command: str) -> cards.Card:
    """Record ``method``'s Table II of ``results`` (:func:`card_table2`) into ``card``:
    :func:`autophoto.cards.record_metrics`; returns the card written."""
    return cards.record_metrics(card, {"table2": card_table2(results, method, command)})


def _assemble(config: dict, vers: dict, blocks: Mapping, method_names: Sequence[str],
              scene_names: Sequence[str]) -> dict:
    """The results dict from per-(scene, method) record blocks, in config order."""
    methods, episodes = {}, {}
    for m in method_names:
        recs = [r for s in scene_names for r in blocks.get((s, m), ())]
        fams = sorted({r["family"] for r in recs}, key=family_sort_key)
        methods[m] = {"families": {f: summarize([r for r in recs if r["family"] == f]) for f in fams},
                      "scenes": {s: summarize(blocks[(s, m)]) for s in scene_names if (s, m) in blocks},
                      "all": summarize(recs)}
        episodes[m] = recs
    return {"config": config, "versions": vers, "methods": methods, "episodes": episodes}


def dumps_results(results: Mapping) -> str:
    """Results as JSON text: indented, one line per episode record (strict JSON, no NaN)."""
    parts = []
    for k, v in results.items():
        if k == "episodes":
            ms = []
            for m, recs in v.items():
                body = ",\n".join("   " + json.dumps(r, separators=(",", ":"), allow_nan=False) for r in recs)
                ms.append(f"  {json.dumps(m)}: [\n{body}\n  ]" if recs else f"  {json.dumps(m)}: []")
            text = "{\n" + ",\n".join(ms) + "\n }" if ms else "{}"
        else:
            text = json.dumps(v, indent=1, allow_nan=False).replace("\n", "\n ")
        parts.append(f" {json.dumps(k)}: {text}")
    return "{\n" + ",\n".join(parts) + "\n}\n"


#: the most a gzipped results file may inflate to (a larger one is refused, not read to the end)
MAX_RESULTS_BYTES = 256 * 2**20


def save_results(results: Mapping, path) -> Path:
    """Write results JSON atomically (temporary file, then ``os.replace``); gzipped when ``path``
    ends in ``.gz`` (about 7x smaller for a whole Table II)."""
    path = Path(path)
    if path.suffix == ".gz":
        from .._io import write_json_gz

        return write_json_gz(path, dumps_results(results))
    return write_text(path, dumps_results(results))


def load_results(path) -> dict:
    """The results :func:`save_results` wrote (``.gz``: gzipped, refused past
    :data:`MAX_RESULTS_BYTES` inflated), as this version reads them (a setting of earlier
    versions that is gone: :func:`autophoto.evaluation.results.read_as_one_world`)."""
    from .results import read_as_one_world

    path = Path(path)
    if path.suffix == ".gz":
        from .._io import read_json_gz

        obj = read_json_gz(path, MAX_RESULTS_BYTES)
    else:
        try:
            obj = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError, OSError) as e:
            if isinstance(e, FileNotFoundError):
                raise
            raise InputError(f"{path} is not a readable results file ({type(e).__name__}: {e})") from None
    if isinstance(obj, dict) and isinstance(obj.get("config"), dict):
        read_as_one_world(obj, str(path))
    return obj


def shipped_table2_path() -> Path:
    """Where the shipped Table II lies (every method, 100 episodes a scene)."""
    return PACKAGE_DIR / "weights" / "table2.gz"


def load_shipped_table2() -> dict | None:
    """The shipped Table II results (its per-episode records without the trajectories), checked
    against its card's SHA-256; None where none is shipped."""
    path = shipped_table2_path()
    if not path.is_file():
        return None
    cards.verify_artifact(path, required=True)
    from .results import read_results

    return read_results(path)


# ------------------------------------------------------------------------------ evaluate
def _method_info(method) -> dict:
    t = type(method)
    info = {"class": f"{t.__module__}.{t.__qualname__}",
            "api": "run_vec" if callable(getattr(method, "run_vec", None)) else "run_episode"}
    kw = getattr(method, "env_kwargs", None)
    if kw:
        info["env_kwargs"] = dict(kw)
    describe = getattr(method, "describe", None)
    if callable(describe):
        d = describe()
        if isinstance(d, Mapping):
            info["describe"] = dict(d)
    return json.loads(json.dumps(info, default=str))


class PerViewScorer:
    """A scorer whose ``score_and_features`` runs one forward pass per view, so a view's score
    and features do not depend on the other views of the call (the single-env result, bit for
    bit); every other attribute (``score``, ``hash``, ``model``...) is the wrapped scorer's."""

    def __init__(self, scorer):
        self.scorer = scorer

    def __getattr__(self, name):
        if name == "scorer":  # not set yet (e.g. while unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.scorer, name)

    def score_and_features(self, images, layers: str = "multi") -> tuple[np.ndarray, np.ndarray]:
        views = [images] if isinstance(images, np.ndarray) and images.ndim == 3 else list(images)
        if not views:
            return self.scorer.score_and_features(views, layers=layers)  # the wrapped scorer's error
        out = [self.scorer.score_and_features([v], layers=layers) for v in views]
        return np.concatenate([s for s, _ in out]), np.concatenate([f for _, f in out])


def _rng_for(seed: int, method: str, key) -> np.random.Generator:
    from ..world.scenes import FAMILIES

    fam = FAMILIES.index(key[0]) if key[0] in FAMILIES else zlib.crc32(key[0].encode())
    return np.random.default_rng([int(seed), zlib.crc32(str(method).encode()), fam, int(key[1])])


def _run_block(name: str, method, vec, starts: list, rule: str, limit: int, seed: int, key, bar) -> list[dict]:
    from ..agents.common import Budget

    if callable(getattr(method, "run_vec", None)):
        infos = list(method.run_vec(vec, starts))
        if len(infos) != len(starts):
            raise RuntimeError(f"method {name!r}: run_vec returned {len(infos)} infos for {len(starts)} start states")
        bar.update(len(starts))
    else:
        if not callable(getattr(method, "run_episode", None)):
            raise TypeError(f"method {name!r} has neither run_episode(env, budget, rng) nor run_vec(vec, starts)")
        env = vec.envs[0]
        env.set_start_states(starts)
        rng = _rng_for(seed, name, key)
        infos = []
        for _ in starts:
            env.reset()
            infos.append(method.run_episode(env, Budget(rule, limit), rng))
            bar.update(1)
    return [episode_record(info, st, i, name) for i, (info, st) in enumerate(zip(infos, starts))]


def _normalise(obj):
    return json.loads(json.dumps(obj))


def _load_checkpoint(path: Path, config: dict, method_info: dict) -> tuple[dict, dict]:
    """Completed blocks of a matching checkpoint, ``{(scene, method): records}``, and the
    checkpoint's ``{method: info}``."""
    hint = f"delete {path} or pass another checkpoint path to start afresh"
    try:
        ck = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"--checkpoint {path} is not a readable evaluation checkpoint ({type(e).__name__}: {e}), "
                         "so it is not touched; give another --checkpoint path") from None
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        raise InputError(f"--checkpoint {path} is not an evaluation checkpoint (format "
                         f"{ck.get('format') if isinstance(ck, dict) else None!r}), so it is not touched; give "
                         "another --checkpoint path (a new file, or one an earlier evaluate wrote)")
    stored = ck.get("config")
    check_config(stored if isinstance(stored, dict) else {}, config, RESUME_KEYS, where=f"checkpoint {path}",
                 made_with="the settings of a different evaluation", hint=hint)
    try:
        old_methods = ck["config"].get("methods", {})
        for m, info in method_info.items():
            if m in old_methods and _normalise(old_methods[m]) != _normalise(info):
                raise InputError(f"checkpoint {path}: method {m!r} was {old_methods[m]} there but is {info} now; "
                                 f"{hint}")
        done = {(s, m) for s, m in ck.get("completed", [])}
        blocks: dict = {}
        for m, recs in ck.get("episodes", {}).items():
            for r in recs:
                if (r["scene"], m) in done:
                    blocks.setdefault((r["scene"], m), []).append(r)
    except (KeyError, TypeError, AttributeError, ValueError) as e:
        if isinstance(e, InputError):
            raise
        raise InputError(f"--checkpoint {path} is corrupt ({type(e).__name__}: {e}), so it is not touched; "
                         "give another --checkpoint path") from None
    for s, m in done:
        blocks.setdefault((s, m), [])
    return blocks, old_methods


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation under the Table II protocol (frozen): ``env``, the
    :class:`~autophoto.env.config.EnvConfig` every method runs in, whose scenes are the scenes
    evaluated, each on its own (``env.scenes``; None: every scene of ``env.split``), with its bank
    and frame size and any other setting (mode 'eval' and the runtime fields are set when the envs
    are built); the seeded starts (``episodes_per_scene``, ``seed``), the baselines' budget
    (``budget_rule``, ``budget_limit``) and ``n_envs`` sub-environments a scene. The methods
    themselves are objects, not configuration: :func:`evaluate`'s first argument, recorded in the
    results' ``config['methods']``. :func:`eval_config` makes one from scenes and settings."""

    env: EnvConfig
    episodes_per_scene: int = EVAL_EPISODES_PER_SCENE
    seed: int = 0
    budget_rule: str = "moves"
    budget_limit: int = BASELINE_BUDGET_STEPS
    n_envs: int = 8
    protocol: str = PROTOCOL

    def __post_init__(self):
        from ..agents.common import Budget
        from ..env.config import check_stored

        Budget(self.budget_rule, self.budget_limit)  # validates the rule and limit
        for n, v, lo in (("episodes_per_scene", self.episodes_per_scene, 1), ("seed", self.seed, 0),
                         ("n_envs", self.n_envs, 1)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InputError(f"{n} must be an integer >= {lo}, got {v!r}")
        check_stored(self.env, "EvalConfig")
        SEED.check("seed", self.seed)
        object.__setattr__(self, "env", self.env.replace(scenes=tuple(self.env.scene_keys())))  # a split's, listed
        if self.protocol != PROTOCOL:
            raise InputError(f"protocol {self.protocol!r}: this version runs {PROTOCOL!r}")


def eval_config(scenes, env_kwargs: Mapping | None = None, bank_size: int = VIEW_BANK_SIZE, size: int = 128,
                **fields_) -> EvalConfig:
    """An :class:`EvalConfig` of ``scenes`` whose env has ``bank_size``, ``size`` and the
    ``env_kwargs`` settings (``{key: value}``, see :mod:`autophoto.env.settings`; the protocol's
    own, ``split``, ``scenes`` and ``mode``, are refused); ``fields_``: its other fields."""
    env, _ = protocol_env(None, bank_size, size, env_kwargs)
    env = dataclasses.replace(env, mode=EnvConfig().mode, scenes=tuple(tuple(k) for k in scene_keys(scenes)))
    return EvalConfig(env=env, **fields_)


def evaluate(methods: Mapping[str, object], config: EvalConfig, scorer=None, bank_cache=BANK_CACHE,
             checkpoint=None, progress: bool = True) -> dict:
    """Run every method on the same seeded start states of every scene (Table II protocol) of
    ``config`` (an :class:`EvalConfig`; :func:`eval_config` makes one from settings).

    ``methods``: ``{name: method}`` (see the module docstring). Per scene (outer loop) ONE
    vector env of ``config.n_envs`` sub-envs (``mode='eval'``) serves every method. Baselines
    get a fresh ``Budget(budget_rule, budget_limit)`` per episode. ``bank_cache``: the view-bank
    folder (None rebuilds every bank in every sub-env: slow). The env's settings are recorded as
    the changes from EnvConfig's defaults (``config['env_kwargs']``, beside ``bank_size`` and
    ``size``); each env's EnvConfig is derived from the recorded config (:func:`env_config`).
    Views are scored one per forward pass (:class:`PerViewScorer`).

    With ``checkpoint`` (a JSON path) the partial results are written atomically after each
    (scene, method) block, and a run finds a matching checkpoint and skips its completed
    blocks (the resumed JSON is byte-identical to an uninterrupted run's); a checkpoint of
    another configuration raises ``ValueError``.

    Returns ``{"config", "versions", "methods": {name: {"families": {family: summary},
    "scenes": {scene: summary}, "all": summary}}, "episodes": {name: [record]}}``.
    """
    if not isinstance(config, EvalConfig):
        raise InputTypeError(f"evaluate takes an EvalConfig (protocol.eval_config makes one), got {type(config).__name__}")
    keys, episodes_per_scene, seed = [tuple(k) for k in config.env.scenes], config.episodes_per_scene, config.seed
    budget_rule, budget_limit, n_envs = config.budget_rule, config.budget_limit, config.n_envs
    cfg = config
    from .._progress import tqdm
    from ..env.photo_env import default_scorer
    from ..env.vector import BatchedAutoPhotoVecEnv

    if not methods:
        raise InputError("no methods to evaluate")
    methods = dict(methods)
    scorer = scorer if scorer is not None else default_scorer()
    for meth in methods.values():
        check_scorer(meth, scorer)
    view_scorer = PerViewScorer(scorer)
    from ..env import settings

    env = dataclasses.replace(cfg.env, split=EnvConfig().split, scenes=None, mode="eval", bank_cache=bank_cache)
    env_kwargs = settings.changes(env, exclude=PROTOCOL_ENV_OWN)
    method_info = {m: _method_info(meth) for m, meth in methods.items()}
    config = _normalise({
        "protocol": PROTOCOL, "scenes": [list(k) for k in keys], "episodes_per_scene": int(episodes_per_scene),
        "seed": int(seed), "budget_rule": budget_rule, "budget_limit": int(budget_limit),
        "scorer_hash": str(scorer.hash), "bank_size": int(env.bank_size), "size": int(env.size),
        "env_kwargs": env_kwargs, "n_envs": int(n_envs), "scoring": SCORING, "methods": method_info,
    })
    vers = versions()
    names = [scene_name(k) for k in keys]
    ck_path = Path(checkpoint) if checkpoint is not None else None
    blocks, ck_methods = {}, {}
    from .._io import reclaim_stale

    if bank_cache:
        reclaim_stale(bank_cache)  # a killed run's half-written view banks
    if ck_path is not None:
        # the checkpoint file is the run: always continued when its config agrees (RESUME_KEYS); its
        # folder may be the user's, so only this file's own temporaries are reclaimed there
        if ck_path.is_dir():
            raise InputError(f"--checkpoint {ck_path} is a folder; give the checkpoint's file name")
        ck_path.parent.mkdir(parents=True, exist_ok=True)
        reclaim_stale(ck_path.parent, target=ck_path.name)
        if ck_path.exists():
            blocks, ck_methods = _load_checkpoint(ck_path, config, method_info)
    # blocks of methods not in this run stay in the checkpoint (but not in the results)
    ck_config = {**config, "methods": {**ck_methods, **method_info}}
    ck_names = list(methods) + [m for m in ck_methods if m not in methods]

    def write_checkpoint():
        res = _assemble(ck_config, vers, blocks, ck_names, names)
        res["format"] = CHECKPOINT_FORMAT
        res["completed"] = [[s, m] for s in names for m in ck_names if (s, m) in blocks]
        save_results(res, ck_path)

    from ..env.settings import keys as setting_keys

    env_keys = set(setting_keys())
    total = len(keys) * len(methods) * int(episodes_per_scene)
    with tqdm(total=total, desc="evaluate", unit="ep", disable=not progress) as bar:
        bar.update(sum(len(r) for b, r in blocks.items() if b[1] in methods))
        for key, sname in zip(keys, names):
            todo = [m for m in methods if (sname, m) not in blocks]
            if not todo:
                continue
            starts = start_states(key, int(episodes_per_scene), int(seed))
            vecs: dict = {}
            try:
                for m in todo:
                    kw = dict(getattr(methods[m], "env_kwargs", None) or {})
                    vk = json.dumps(kw, sort_keys=True, default=str)
                    if vk not in vecs:
                        env_kw = {k: v for k, v in kw.items() if k in env_keys}  # EnvConfig settings
                        vec_kw = {k: v for k, v in kw.items() if k not in env_keys}  # e.g. cache_size
                        vecs[vk] = BatchedAutoPhotoVecEnv(int(n_envs), scorer=view_scorer, **vec_kw,
                                                          config=env_config(config, key, bank_cache, env_kw))
                    bar.set_postfix_str(f"{sname} {m}")
                    blocks[(sname, m)] = _run_block(m, methods[m], vecs[vk], starts, budget_rule, int(budget_limit),
                                                    int(seed), key, bar)
                    if ck_path is not None:
                        write_checkpoint()
            finally:
                for v in vecs.values():
                    v.close()
    return _assemble(config, vers, {b: r for b, r in blocks.items() if b[1] in methods}, list(methods), names)


# ------------------------------------------------------------------------------ combine and report
def merge_results(a: Mapping, b: Mapping) -> dict:
    """Combine two results of the same protocol (e.g. one per split, or other methods): every
    config key but the scenes and methods must agree; a (scene, method) block present in both
    must be identical. Summaries are recomputed."""
    ca, cb = a["config"], b["config"]
    diff = config_diff(ca, cb, [k for k in MATCH_KEYS if k != "scenes"])
    if diff:
        raise InputError("cannot merge results of different protocols: " +
                         "; ".join(f"{k}: {x!r} vs {y!r}" for k, x, y in diff))
    scenes = [list(s) for s in ca["scenes"]]
    scenes += [list(s) for s in cb["scenes"] if list(s) not in scenes]
    minfo = dict(ca.get("methods", {}))
    for m, info in cb.get("methods", {}).items():
        if m in minfo and _normalise(minfo[m]) != _normalise(info):
            raise InputError(f"method {m!r} differs between the results: {minfo[m]} vs {info}")
        minfo.setdefault(m, info)
    method_names = list(a["episodes"]) + [m for m in b["episodes"] if m not in a["episodes"]]
    blocks: dict = {}
    for res in (a, b):
        own: dict = {}
        for m, recs in res["episodes"].items():
            for r in recs:
                own.setdefault((r["scene"], m), []).append(r)
        for blk, recs in own.items():
            if blk in blocks and _normalise(blocks[blk]) != _normalise(recs):
                raise InputError(f"scene {blk[0]}, method {blk[1]!r} is in both results with different episodes")
            blocks[blk] = recs
    va, vb = a.get("versions", {}), b.get("versions", {})
    vers = {k: va.get(k) if va.get(k) == vb.get(k) else sorted({str(va.get(k)), str(vb.get(k))})
            for k in list(va) + [k for k in vb if k not in va]}
    config = {**_normalise(ca), "scenes": scenes, "methods": minfo}
    return _assemble(config, vers, blocks, method_names, [f"{f}/{int(s)}" for f, s in scenes])


def scene_taus(results: Mapping, scorer, bank_cache=BANK_CACHE, progress: bool = True) -> dict[str, float]:
    """Each scene's scene-wide threshold (:attr:`~autophoto.env.threshold.ViewBank.scene_tau`)
    under the results' protocol: its bank size and frame size, with ``scorer`` (which must
    be the results' scorer: its hash is checked first), from the bank cache (built where missing).
    For :func:`add_scene_wide`."""
    from ..env.threshold import build_bank
    from ..world.scenes import make_scene

    cfg = results["config"]
    if cfg.get("scorer_hash") != scorer.hash:
        raise InputError(f"the results were scored by {cfg.get('scorer_hash')}, not by this scorer ({scorer.hash}): "
                         "pass the aesthetic model the results were made with")
    out = {}
    for fam, seed in cfg["scenes"]:
        bank = build_bank(make_scene(fam, int(seed)), scorer.score, scorer.hash, n=int(cfg["bank_size"]),
                          size=int(cfg["size"]), cache_dir=bank_cache, progress=progress)
        out[f"{fam}/{int(seed)}"] = bank.scene_tau
    return out


def table2_places_markdown(results: Mapping) -> str:
    """Where each method's captures are, per family: the mean distance from the start (m) and
    the success rate against the scene-wide threshold (mean + std of the whole home's bank) ±
    SE. Under the local tau, turning on the spot can be enough; these columns show which methods
    find better places in the home, not only better directions."""
    methods, cfg = results["methods"], results.get("config", {})
    names = sorted(methods, key=method_sort_key)
    fams = sorted({f for m in methods.values() for f in m["families"]}, key=family_sort_key)
    head = (["Method"] + [f"{FAMILY_LABELS.get(f, f)}: from start (m)" for f in fams]
            + [f"{FAMILY_LABELS.get(f, f)}: above scene-wide tau (%)" for f in fams])
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join([":---"] + [":---:"] * (len(head) - 1)) + "|"]
    for m in names:
        fs = [methods[m]["families"].get(f) or {} for f in fams]
        dist = [f"{s['mean_distance_m']:.2f}" if s.get("mean_distance_m") is not None else "—" for s in fs]
        wide = [f"{100 * s['success_scene_rate']:.1f} ± {100 * s['success_scene_se']:.1f}"
                if s.get("success_scene_rate") is not None else "—" for s in fs]
        lines.append("| " + " | ".join([method_label(m, cfg.get("budget_limit"))] + dist + wide) + " |")
    return "\n".join(lines) + "\n"


def _cell(summary: Mapping | None) -> str:
    if not summary or not summary.get("n"):
        return "—"
    return f"{100 * summary['success_rate']:.1f} ± {100 * summary['success_se']:.1f}"


def table2_markdown(results: Mapping, paper: bool = True) -> str:
    """A markdown table shaped like the paper's Table II: one row per method (paper order,
    unknown names after), one column per family ("81.7 ± 0.9": success %, binomial SE),
    and (``paper=True``) the paper's numbers for reference (:data:`PAPER_TABLE_II`)."""
    methods = results["methods"]
    cfg = results.get("config", {})
    names = sorted(methods, key=method_sort_key)
    fams = sorted({f for m in methods.values() for f in m["families"]}, key=family_sort_key)
    head = ["Method"] + [FAMILY_LABELS.get(f, f) for f in fams]
    pfams = list(FAMILY_ORDER)
    if paper:
        head.append("paper: " + " / ".join(PAPER_TABLE_II["datasets"][f] for f in pfams))
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join([":---"] + [":---:"] * (len(head) - 1)) + "|"]
    for m in names:
        c = canonical_method(m)
        row = [method_label(m, cfg.get("budget_limit"))] + [_cell(methods[m]["families"].get(f)) for f in fams]
        if paper:
            ref = PAPER_TABLE_II["success_pct"].get(c)
            row.append(" / ".join(f"{ref[f][0]:.1f} ± {ref[f][1]:.1f}" for f in pfams) if ref else "—")
        lines.append("| " + " | ".join(row) + " |")
    ns = ", ".join(f"{f}: N = {max((methods[m]['families'].get(f) or {}).get('n') or 0 for m in names)}"
                   for f in fams)
    rules = cfg.get("budget_rules") or [cfg.get("budget_rule", "?")]
    note = (f"Success rate phi(s_T) > tau (%) ± binomial standard error; {ns}; baselines' budget: "
            f"{cfg.get('budget_limit', '?')} {rules[0]} (unmarked rows)"
            + "".join(f", {cfg.get('budget_limit', '?')} {r} (marked; only methods that probe differ)"
                      for r in rules[1:])
            + f"; learned agents capture on their own (cap {MAX_EPISODE_ACTIONS} actions); seed {cfg.get('seed', '?')}.")
    if paper:
        note += " Paper: " + PAPER_TABLE_II["citation"] + "."
    return "\n".join(lines) + "\n\n" + note + "\n"


def table2_reading(results: Mapping) -> str:
    """What notebook 05 reads off a Table II, as markdown bullets built from ``results`` (an
    ``evaluate`` / :func:`combine_budget_rules` dict): the binomial standard error of the learned
    agent's first family worked out, its median episode length per family, Greedy's probes an
    episode and success with free probes, and Greedy under the 16-actions rule beside Random.
    A method or family the results lack is left out."""
    methods = results["methods"]
    fams = sorted({f for m in methods.values() for f in m["families"]}, key=family_sort_key)

    def fam(m, f):
        s = (methods.get(m) or {}).get("families", {}).get(f)
        return s if s and s.get("n") else None

    def per_family(m, fmt):
        vals = [fmt(fam(m, f)) for f in fams if fam(m, f)]
        return " / ".join(vals), " / ".join(FAMILY_LABELS.get(f, f) for f in fams if fam(m, f))

    lines = []
    agent = next((fam("autophoto", f) for f in fams if fam("autophoto", f)), None)
    if agent is not None:
        f0 = next(f for f in fams if fam("autophoto", f))
        p, n = agent["success_rate"], agent["n"]
        lines.append(f"* **The standard error, worked out.** AutoPhoto in {FAMILY_LABELS.get(f0, f0)}: "
                     f"{100 * p:.1f} % over N = {n} gives sqrt({p:.3f} x {1 - p:.3f} / {n}) = "
                     f"{math.sqrt(p * (1 - p) / n):.4f}, the ± {100 * agent['success_se']:.1f} of the table.")
        med, where = per_family("autophoto", lambda s: f"{s['median_steps']:g}")
        lines.append(f"* **Episode length.** The learned agent captures after a median of {med} actions ({where}); "
                     f"the baselines get {results.get('config', {}).get('budget_limit', 16)}.")
    if any(fam("greedy", f) for f in fams):
        probes, where = per_family("greedy", lambda s: f"{s['mean_probes']:.0f}")
        rate, _ = per_family("greedy", lambda s: f"{100 * s['success_rate']:.1f}")
        lines.append(f"* **Greedy with free probes** (16 moves) looks at {probes} neighbouring views an episode "
                     f"({where}) and succeeds in {rate} % of episodes.")
    if any(fam("greedy@actions", f) for f in fams) and any(fam("random", f) for f in fams):
        g, where = per_family("greedy@actions", lambda s: f"{100 * s['success_rate']:.1f}")
        r, _ = per_family("random", lambda s: f"{100 * s['success_rate']:.1f}")
        lines.append(f"* **Greedy under 16 actions** (probes and undos counted): {g} % ({where}), "
                     f"beside Random's {r} %.")
    return "\n".join(lines)


__all__ = ["MOVE_KINDS", "move_counts", "env_config", "protocol_env", "PerViewScorer", "check_card_record", "standard_protocol", "STANDARD_SPLITS",
           "artifact_card", "record_targets", "record_table2",
           "card_table2", "table2_reading", "CARD_KEYS", "add_scene_wide", "scene_taus", "table2_places_markdown", "load_shipped_table2", "shipped_table2_path", "MAX_RESULTS_BYTES", "combine_budget_rules", "split_rule", "method_label", "evaluate", "start_states", "summarize", "episode_record", "table2_markdown", "merge_results",
           "save_results", "load_results", "dumps_results", "versions", "scene_keys", "scene_name",
           "canonical_method", "method_sort_key", "PAPER_TABLE_II", "METHOD_ORDER", "METHOD_LABELS",
           "FAMILY_ORDER", "FAMILY_LABELS", "MATCH_KEYS", "PROTOCOL", "CHECKPOINT_FORMAT"]


def evaluate_named(names: Sequence[str], scenes, env_kwargs: Mapping | None = None, budget: str = "both",
                   agent=None, imitation=None, deterministic: bool = False, bank_cache=BANK_CACHE,
                   checkpoint=None, scorer=None, progress=print, **fields_) -> dict:
    """Table II of the methods ``names`` (:func:`~autophoto.evaluation.methods.make_method`:
    ``agent`` and ``imitation`` are the learned methods' files, None the shipped ones) on
    ``scenes``, under the baselines' budget rule ``budget`` ('moves', 'actions' or 'both': each
    probing method run under both, :func:`combine_budget_rules`). ``checkpoint``: a path prefix,
    the partial results of each rule in ``PREFIX.<rule>.json``; ``fields_``: the
    :class:`EvalConfig`'s other fields (episodes_per_scene, seed, budget_limit, n_envs)."""
    from .methods import PROBING, make_method

    rules = ["moves", "actions"] if budget == "both" else [budget]
    by_rule = {}
    for k, rule in enumerate(rules):
        # the rule only changes what probes cost: Random, Rule of Thirds and Key Frame never
        # probe (the same episodes under both rules) and the learned agents have no budget
        run_names = [m for m in names if k == 0 or m in PROBING]
        if not run_names:
            continue
        methods = {m: make_method(m, agent=agent, imitation=imitation, deterministic=deterministic) for m in run_names}
        config = eval_config(scenes, env_kwargs, budget_rule=rule, **fields_)
        if progress:
            progress(f"budget rule {rule!r}: {', '.join(run_names)} on {len(config.env.scenes)} scenes x "
                     f"{config.episodes_per_scene} episodes")
        ck = Path(f"{checkpoint}.{rule}.json") if checkpoint else None
        by_rule[rule] = evaluate(methods, config=config, bank_cache=bank_cache, checkpoint=ck, scorer=scorer)
    return combine_budget_rules(by_rule) if len(by_rule) > 1 else next(iter(by_rule.values()))
