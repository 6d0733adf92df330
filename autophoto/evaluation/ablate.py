"""The paper's Table III (Sec. 7.5): the ablations, each trained by the same recipe and evaluated
with the Table II protocol from the same starts.

A variant is a named set of :class:`~autophoto.agents.ppo.AgentConfig` overrides
(:data:`VARIANTS`); one grid point is ``(variant, training seed)``, and everything it does is a
pure function of ``(AblationConfig, variant, seed, out)``: :func:`run_point` trains it into
``out/<variant>-s<seed>/`` (resumable: :func:`autophoto.agents.ppo.train`), then evaluates it
on the protocol's scenes into ``out/eval/<variant>-s<seed>.json`` (checkpointed per scene, so
a killed evaluation continues). So a point runs wherever a worker is: this process, or one
worker of a cluster handed the same folder.

:func:`ablate` runs the grid (``only``: some variants), then :func:`table3` gathers every
finished point into ``out/table3.json`` and a markdown Table III beside the paper's rows
(``out/table3.md``). The grid's configuration is stored in ``out/ablate.json``; running again
with another configuration is refused, naming what differs.

    autophoto ablate --preset cpu --out runs/ablate [--only full no-lstm] [--resume]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ..agents.config import CPU, AgentConfig
from ..env.config import FLAT_SETTINGS
from ..env.ranges import SEED
from ..errors import AutoPhotoError, InputError, MissingFileError, OperationError
from ..paths import BANK_CACHE, WEIGHTS_DIR
from ..world.scenes import split_scenes
from .names import PAPER_TABLE_III

#: the step budget of every ablation run (the shipped agent's training success passes 0.88 near
#: 100k steps and levels off by ~150k; 150k costs about 30 minutes a run on our 2-core CPU)
ABLATION_STEPS = 150_000
#: variants trained with a second seed: the seed-to-seed spread beside the binomial errors
SPREAD_VARIANTS = ("full", "no-lstm")
#: Table III as shipped (the summaries of a finished grid from ``autophoto ablate``, gzipped, with
#: its card ``table3.json``; ``tools/ship_ablations.py`` writes both)
SHIPPED_TABLE3 = WEIGHTS_DIR / "table3.gz"
#: the ``kind`` of a Table III results file
TABLE3_KIND = "table3"
#: the grid points whose agents are shipped beside the shipped Table III (notebook 06 and the docs
#: watch them without training): the full model, the memoryless one and the 5-action one, each as
#: ``weights/ablate-<variant>.pt`` with its card (:func:`shipped_agent_path`)
SHIPPED_AGENT_VARIANTS = ("full", "no-lstm", "five-actions")


@dataclass(frozen=True)
class Variant:
    """One row of Table III: its name, the paper's label, and what it changes: AgentConfig fields
    (``lstm``) or settings of the agent's env (``reward.score_diff``, ``features``, ``n_actions``)."""

    name: str
    label: str
    overrides: tuple = ()  # ((AgentConfig field or env setting key, value), ...)
    removes: str = ""  # what the variant takes away, in a few words


#: the rows, in the paper's order (Table III), the full method last
VARIANTS: dict[str, Variant] = {v.name: v for v in (
    Variant("no-score-diff-exploration", "w/o score diff., explor.",
            (("reward.score_diff", False), ("reward.exploration", False)),
            "both shaping terms of the move reward"),
    Variant("no-score-diff", "w/o score diff.", (("reward.score_diff", False),), "the score-difference term"),
    Variant("no-exploration", "w/o explor.", (("reward.exploration", False),), "the exploration bonus"),
    Variant("no-lstm", "w/o LSTM", (("lstm", False),), "the policy's memory (an MLP of the same widths)"),
    Variant("last-layer", "w/o multilayer feats.", (("features", "last"),),
            "the features of the first three stages (last stage only)"),
    Variant("five-actions", "w/o 10, 90 deg rotation", (("n_actions", 5),), "the 10 and 90 degree turns"),
    Variant("full", "our full method", (), "nothing"),
)}


def _grid_agent():
    return replace(CPU, total_steps=ABLATION_STEPS)


@dataclass(frozen=True)
class AblationConfig:
    """The grid: ``agent``, the :class:`~autophoto.agents.ppo.AgentConfig` every point starts
    from (its preset, the step budget ``total_steps``, the main training seed ``seed``, and its
    ``env``: the environment every run trains in and the evaluation runs in, e.g. ``tau_k=50``,
    the view banks' size and the frame size), each variant changing a few of its fields; the
    second training seed, the aesthetic model, and the Table II protocol of the evaluation."""

    agent: AgentConfig = field(default_factory=_grid_agent)
    """the agent every point starts from: its preset, step budget, main seed and env"""
    spread_seed: int | None = 1
    """the second training seed of the full and no-lstm variants (None: none)"""
    weights: str | None = None
    """aesthetic model (None: the shipped one)"""
    splits: tuple[str, ...] = ("apartments/test", "lofts/test")
    """the evaluation's splits"""
    episodes_per_scene: int = 20
    """the evaluation's seeded starts per scene"""
    eval_seed: int = 0
    """the seed of the evaluation's starts"""
    variants: tuple[str, ...] = field(default_factory=lambda: tuple(VARIANTS))
    """the grid's variants"""

    #: the fields of the flat form (schema 1) that went into ``agent`` (see :meth:`migrate`)
    FLAT_AGENT_KEYS = ("preset", "steps", "seed", FLAT_SETTINGS, "agent_overrides", "bank_size", "size")

    def __post_init__(self):
        if not isinstance(self.agent, AgentConfig):
            raise InputError(f"agent must be an AgentConfig, got {type(self.agent).__name__}")
        object.__setattr__(self, "splits", tuple(self.splits))
        object.__setattr__(self, "variants", tuple(self.variants))
        bad = [v for v in self.variants if v not in VARIANTS]
        if bad:
            raise InputError(f"unknown ablation variant(s) {', '.join(bad)}; known: {', '.join(VARIANTS)}")
        for name, v, lo in (("episodes_per_scene", self.episodes_per_scene, 1), ("eval_seed", self.eval_seed, 0)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InputError(f"{name} must be an integer >= {lo}, got {v!r}")
        SEED.check("eval_seed", self.eval_seed)
        if self.spread_seed is not None:
            SEED.check("spread_seed", self.spread_seed)
        for split in self.splits:
            split_scenes(split)  # an unknown split or a seed past the bound: now

    def points(self) -> list[tuple[str, int]]:
        """Every ``(variant, seed)`` of the grid, in :data:`VARIANTS` order."""
        seed = int(self.agent.seed)
        out = [(v, seed) for v in VARIANTS if v in self.variants]
        if self.spread_seed is not None and self.spread_seed != seed:
            out += [(v, int(self.spread_seed)) for v in SPREAD_VARIANTS if v in self.variants]
        return out

    def to_json(self) -> dict:
        """The nested form (schema :data:`~autophoto.env.config.SCHEMA`), ``agent`` its own."""
        from ..env.config import SCHEMA

        d = {"schema": SCHEMA}
        for f in fields(self):
            v = getattr(self, f.name)
            d[f.name] = v.to_json() if f.name == "agent" else (list(v) if isinstance(v, tuple) else v)
        return d

    @classmethod
    def migrate(cls, d: Mapping) -> dict:
        """A stored grid config in today's nested form: the flat form of earlier versions (a
        Table III's ``config``, a grid's ``ablate.json``) has its agent preset, step budget,
        training seed, ``agent_overrides`` and env settings, and the evaluation's bank and frame
        sizes, in fields of its own; they make ``agent``. An evaluation bank or frame size other
        than the agent's cannot be written any more, and is refused."""
        from ..agents import ppo
        from ..env.config import SCHEMA, migrate_flat

        d = dict(d)
        if "schema" in d:
            return migrate_flat(d, (), where="the grid's configuration")  # checks the version
        where = "the grid's configuration"
        preset = d.pop("preset", "cpu")
        base = ppo.preset(preset) if preset in ppo.PRESETS else ppo.AgentConfig(preset=preset)
        names = {f.name for f in fields(ppo.AgentConfig)}
        over, env = {}, {}
        for k, v in d.pop("agent_overrides", None) or ():
            (over if k in names else env)[k] = _frozen(v)
        if "steps" in d:
            over["total_steps"] = d.pop("steps")
        if "seed" in d:
            over["seed"] = d.pop("seed")
        from ..env.settings import stored

        env.update(stored(dict(map(tuple, d.pop(FLAT_SETTINGS, None) or ())), where))
        for k in ("bank_size", "size"):  # the evaluation's, the agent's too now
            if k in d:
                v = d.pop(k)
                if env.get(k, getattr(base.env, k)) != v:
                    raise InputError(f"{where} evaluates with {k}={v} but trains with "
                                     f"{env.get(k, getattr(base.env, k))}; this version uses one {k} for both "
                                     "(the agent's env)")
        agent = replace(base, **over).with_env(env)
        return {"schema": SCHEMA, "agent": agent.to_json(), **d}

    @classmethod
    def from_json(cls, d: Mapping) -> AblationConfig:
        """The config :meth:`to_json` wrote, or a flat one of earlier versions migrated
        (:meth:`migrate`); an unknown field is refused, naming it."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names - {"schema"} - (set() if "schema" in d else set(cls.FLAT_AGENT_KEYS)))
        if unknown:
            raise InputError(f"not fields of an ablation grid's config: {', '.join(unknown)}; known: "
                             f"{', '.join(sorted(names))}")
        d = cls.migrate(d)
        d.pop("schema")
        if "agent" in d:
            d["agent"] = AgentConfig.from_json(d["agent"])
        return cls(**d)

    def scorer(self):
        """The grid's aesthetic model as a Scorer: ``weights``, else the shipped model."""
        from ..aesthetics.model import Scorer, load_weights
        from ..env.photo_env import default_scorer
        from ..paths import resolve_shipped

        return Scorer(load_weights(resolve_shipped(self.weights))) if self.weights else default_scorer()


def _frozen(v):
    """A JSON value as the frozen config holds it (lists as tuples, recursively)."""
    return tuple(_frozen(x) for x in v) if isinstance(v, list) else v


def point_name(variant: str, seed: int) -> str:
    return f"{variant}-s{int(seed)}"


def agent_config(cfg: AblationConfig, variant: str, seed: int):
    """The :class:`~autophoto.agents.ppo.AgentConfig` of one grid point: the grid's ``agent``
    with ``seed`` and the variant's overrides (AgentConfig fields, or settings of its env)."""
    names = {f.name for f in fields(AgentConfig)}
    over = {k: v for k, v in VARIANTS[variant].overrides if k in names}
    env = {k: v for k, v in VARIANTS[variant].overrides if k not in names}
    a = replace(cfg.agent, seed=int(seed), **over)
    return a.with_env(env) if env else a


def eval_config(cfg: AblationConfig):
    """The :class:`~autophoto.evaluation.protocol.EvalConfig` of every point: the grid's splits,
    episodes and evaluation seed, in the grid's env (its agent's: bank and frame size, every other
    setting) less the scenes (the protocol's) and what a variant changes (each point's agent
    brings its features and actions: :func:`_agent_env_kwargs`)."""
    from ..env.config import EnvConfig
    from .protocol import EvalConfig, scene_keys

    base = EnvConfig()
    env = replace(cfg.agent.env, split=base.split, scenes=tuple(tuple(k) for k in scene_keys(list(cfg.splits))),
                  features=base.features, n_actions=base.n_actions)
    return EvalConfig(env=env, episodes_per_scene=int(cfg.episodes_per_scene), seed=int(cfg.eval_seed))


def _scorer(cfg: AblationConfig):
    return cfg.scorer()


def _agent_env_kwargs(acfg) -> dict:
    """The env settings an agent needs to act (its observation and action space), for the
    protocol's environments."""
    from ..env.config import EnvConfig

    base = EnvConfig()
    return {k: getattr(acfg.env, k) for k in ("features", "n_actions") if getattr(acfg.env, k) != getattr(base, k)}


def train_point(cfg: AblationConfig, variant: str, seed: int, out, scorer=None, bank_cache=BANK_CACHE,
                progress: bool = True, device: str = "cpu") -> Path:
    """Train one grid point into ``out/<variant>-s<seed>`` (continuing a run there; skipped when
    its ``final.pt`` has the step budget). Returns the folder."""
    from ..agents import ppo

    run = Path(out) / point_name(variant, seed)
    acfg = agent_config(cfg, variant, seed)
    if _trained(run, acfg):
        return run
    ppo.train(acfg, run, resume=(run / "config.json").exists(), scorer=scorer or _scorer(cfg),
              bank_cache=bank_cache, device=device, progress=progress)
    return run


def _trained(run: Path, acfg) -> bool:
    """Whether the point's folder ``run`` holds a ``final.pt`` trained to ``acfg``'s step budget."""
    return (run / "final.pt").is_file() and _steps_done(run) >= acfg.total_steps


def _steps_done(run: Path) -> int:
    import json

    try:
        return int(json.loads((run / "checkpoints" / "state.json").read_text()).get("num_timesteps", 0))
    except (OSError, ValueError, AttributeError, TypeError):  # no state yet, or a damaged one: the run resumes
        return 0


def evaluate_point(cfg: AblationConfig, variant: str, seed: int, out, scorer=None, bank_cache=BANK_CACHE,
                   progress: bool = True) -> dict:
    """Table II of one trained grid point on the grid's splits (the protocol's seeded starts,
    the same for every point), checkpointed per scene; written to ``out/eval/<point>.json``."""
    from ..agents.ppo import load_agent
    from .protocol import evaluate, load_results, save_results

    name = point_name(variant, seed)
    path = Path(out) / "eval" / f"{name}.json"
    if path.is_file():
        return load_results(path)
    agent = load_agent(Path(out) / name / "final.pt")
    agent.env_kwargs = _agent_env_kwargs(agent_config(cfg, variant, seed))
    res = evaluate({"autophoto": agent}, eval_config(cfg), scorer=scorer or _scorer(cfg), bank_cache=bank_cache,
                   checkpoint=Path(out) / "eval" / f"{name}.ck.json", progress=progress)
    save_results(res, path)
    return res


def run_point(cfg: AblationConfig, variant: str, seed: int, out, **kw) -> dict:
    """Train, then evaluate, one grid point (a pure function of its arguments)."""
    scorer = kw.pop("scorer", None) or _scorer(cfg)
    ev_kw = {k: kw[k] for k in ("bank_cache", "progress") if k in kw}
    train_point(cfg, variant, seed, out, scorer=scorer, **kw)
    return evaluate_point(cfg, variant, seed, out, scorer=scorer, **ev_kw)


def shipped_agent_path(variant: str) -> Path:
    """Where the agent of ``variant`` (the grid's main seed) of the shipped Table III is shipped."""
    if variant not in VARIANTS:
        raise InputError(f"unknown ablation variant {variant!r}; known: {', '.join(VARIANTS)}")
    return WEIGHTS_DIR / f"ablate-{variant}.pt"


def _shipped_point(cfg: AblationConfig, variant: str, seed: int) -> Path | None:
    """The shipped agent of this grid point, if one is shipped and its card says it is this very
    point (the same agent config, trained to the budget, on the grid's aesthetic model)."""
    import json

    from ..cards import read_card

    path = shipped_agent_path(variant)
    card = read_card(path, required=False) if path.is_file() else None
    if card is None:
        return None
    want = json.loads(json.dumps(agent_config(cfg, variant, seed).to_json()))
    try:  # a card of an earlier version holds the flat form: read by migrating it
        got = AgentConfig.from_json(card.config).to_json()
    except (TypeError, ValueError):
        got = None
    ok = got == want and int(getattr(card, "steps", None) or 0) >= int(cfg.agent.total_steps)
    if ok and cfg.weights:
        ok = Path(str(getattr(card, "aesthetic_model", None) or "")).name == Path(cfg.weights).name
    return path if ok else None


def point_agent(cfg: AblationConfig, variant: str, seed: int, out, train: bool = True, **train_kw):
    """The trained agent of one grid point, set up for the protocol's environments (its
    ``env_kwargs``: the action count and features the point was trained with): the grid's own
    ``out/<point>/final.pt`` when trained to the budget; else the shipped agent of that point
    (:data:`SHIPPED_AGENT_VARIANTS`, used only when its card's config is the point's); else it is
    trained into ``out`` now (``train``; ``train_kw`` go to :func:`train_point`), or
    FileNotFoundError says how to make it."""
    from ..agents.ppo import load_agent

    run = Path(out) / point_name(variant, seed)
    acfg = agent_config(cfg, variant, seed)
    if _trained(run, acfg):
        path = run / "final.pt"
    elif (path := _shipped_point(cfg, variant, seed)) is None:
        if not train:
            raise MissingFileError(f"{run / 'final.pt'}: not trained, and no shipped agent is this point; "
                                   f"train it with `autophoto ablate ... --out {out} --only {variant} --resume`")
        path = train_point(cfg, variant, seed, out, **train_kw) / "final.pt"
    agent = load_agent(path)
    agent.env_kwargs = _agent_env_kwargs(acfg)
    return agent



# ------------------------------------------------------------------------------ a tiny grid, and what notebook 06 reads
#: the agent of a tiny grid (notebook 06's quick mode, its exercises, smoke tests): the cpu
#: recipe on two environments, short rollouts, two training homes, 300-view banks, no milestone
#: checkpoints (its step budget is :func:`quick_grid`'s)
QUICK_AGENT = replace(CPU, n_envs=2, n_steps=64, n_minibatches=2, n_epochs=2, milestones=(), checkpoint_minutes=1.0,
                      env=CPU.env.replace(bank_size=300, scenes=(("apartments", 0), ("apartments", 1))))
#: where notebook 06 trains its quick grid (relative to the notebook's folder)
QUICK_GRID_DIR = "runs/nb06_quick"
#: the folder of a finished grid that notebook 06 reads in full mode, where this variable names none
GRID_ENV = "AUTOPHOTO_ABLATE_GRID"
DEFAULT_GRID_DIR = "runs/ablate"


def quick_grid(variants: Sequence[str] = ("no-lstm", "full"), steps: int = 256, episodes_per_scene: int = 2,
               env=None, **kw) -> AblationConfig:
    """A tiny grid that trains and evaluates in seconds a point: :data:`QUICK_AGENT` with
    ``steps`` environment steps a point (and ``env``: settings of its env, e.g. ``{"tau_k": 300}``),
    one seed, evaluated on one apartment and one loft (``apartments/1003``, ``lofts/2003``) from
    ``episodes_per_scene`` starts each, with 300-view banks. Its numbers show the mechanics and
    say nothing about the variants. ``kw``: other :class:`AblationConfig` fields."""
    agent = replace(QUICK_AGENT, total_steps=int(steps))
    return AblationConfig(**{"agent": agent.with_env(env) if env else agent, "variants": tuple(variants),
                             "spread_seed": None, "splits": ("apartments/1003", "lofts/2003"),
                             "episodes_per_scene": int(episodes_per_scene), **kw})


def build_banks(cfg: AblationConfig, scorer=None, bank_cache=BANK_CACHE) -> list[tuple[str, int]]:
    """Build (or find in ``bank_cache``) the view banks every point of ``cfg`` needs: those of the
    training homes of each point and of the evaluation scenes of the grid's splits, each at the
    size its environments use. A bank is cached by scene, scorer, size and seed, so the points
    then find theirs; returns the scene keys, in the order built. Notebook 06 calls it before its
    quick grid so that the cell that trains the grid does only the training."""
    from ..env.threshold import build_bank
    from ..world import make_scene
    from .protocol import scene_keys

    scorer = scorer or _scorer(cfg)
    wanted: dict[tuple[str, int], tuple[int, int]] = {}
    for variant, seed in cfg.points():
        acfg = agent_config(cfg, variant, seed)
        for key in acfg.scene_keys():
            wanted.setdefault(tuple(key), (int(acfg.env.bank_size), int(acfg.env.size)))
    for key in scene_keys(list(cfg.splits)):
        wanted.setdefault(tuple(key), (int(cfg.agent.env.bank_size), int(cfg.agent.env.size)))
    for (family, seed), (n, size) in wanted.items():
        build_bank(make_scene(family, seed), scorer.score, scorer.hash, n=n, size=size, cache_dir=bank_cache,
                   progress=False)
    return list(wanted)


@dataclass
class NotebookGrid:
    """What notebook 06 shows: the grid's configuration and folder, its Table III, the grid's
    aesthetic model and where the table came from, in words (paths relative)."""

    cfg: AblationConfig
    grid: Path
    t3: dict
    scorer: object
    source: str


def _shown(path: Path) -> str:
    """``path`` as a reader should see it: relative to the working directory or, outside it, to
    the package's parent (the repository: ``autophoto/weights/...``), else its name."""
    from ..paths import PACKAGE_DIR

    path = Path(path)
    for base in (Path.cwd(), PACKAGE_DIR.parent):
        try:
            return path.resolve().relative_to(base.resolve()).as_posix()
        except ValueError:
            continue
    return path.name if path.is_absolute() else path.as_posix()


def notebook_table3(quick: bool, grid=None, progress: bool = True) -> NotebookGrid:
    """Notebook 06's Table III in one call. Quick: :func:`quick_grid` trained and evaluated into
    :data:`QUICK_GRID_DIR` (continued where it is already there). Full: the finished grid in
    ``grid`` (default: the folder named by ``$AUTOPHOTO_ABLATE_GRID``, else ``runs/ablate``) when
    it holds a ``table3.json``; else the shipped Table III (:func:`load_shipped_table3`, whose
    configuration becomes the grid's, so that the agents read or trained later are the shipped
    table's points); with neither, the grid of the default :class:`AblationConfig` is run there
    (hours: ``docs/ablation-grid.md``)."""
    import os

    shipped = None
    if quick:
        cfg, grid = quick_grid(variants=("no-lstm", "full")), Path(grid or QUICK_GRID_DIR)
    else:
        shipped = load_shipped_table3()
        cfg = AblationConfig.from_json(shipped["config"]) if shipped is not None else AblationConfig()
        grid = Path(grid or os.environ.get(GRID_ENV) or DEFAULT_GRID_DIR)
    scorer = cfg.scorer()
    if shipped is not None and not (grid / "table3.json").exists():
        return NotebookGrid(cfg, grid, shipped, scorer, f"the shipped Table III ({_shown(SHIPPED_TABLE3)}) and "
                                                        "the agents shipped beside it")
    t3 = ablate(cfg, grid, resume=(grid / "ablate.json").exists(), scorer=scorer, progress=progress and not quick)
    return NotebookGrid(cfg, grid, t3, scorer, f"the grid in {_shown(grid)}")


# ------------------------------------------------------------------------------ episodes, read
def recorded_behaviour(records: Sequence[Mapping]) -> dict:
    """How recorded episodes (:func:`~autophoto.evaluation.capture.run_recorded`) went: their
    number, success and forced-capture rates, median length in actions, and the mean number of
    revisited poses an episode (a pose the camera stood at before in the same episode; the
    CAPTURE step, which does not move, is not counted)."""
    from ..constants import CAPTURE_ACTION

    if not records:
        raise InputError("no recorded episodes")
    poses = [[tuple(s["pose"]) for s in r["steps"] if s.get("action") != CAPTURE_ACTION] for r in records]
    return {"episodes": len(records),
            "success": float(np.mean([bool(r["info"]["success"]) for r in records])),
            "forced": float(np.mean([bool(r["info"].get("forced_capture", False)) for r in records])),
            "median_steps": float(np.median([r["info"]["steps"] for r in records])),
            "revisits": float(np.mean([len(p) - len(set(p)) for p in poses]))}


def memory_reading(memoryless: Mapping, full: Mapping) -> str:
    """One sentence on what the memoryless agent's episodes show beside the full agent's from the
    same starts (:func:`recorded_behaviour` of each): whether it loops (revisits more poses and runs
    longer or to the cap more often), stops early (shorter episodes without more revisits), or
    neither, with the numbers it rests on."""
    rev, rev_f = memoryless["revisits"], full["revisits"]
    med, med_f = memoryless["median_steps"], full["median_steps"]
    forced, forced_f = memoryless["forced"], full["forced"]
    nums = (f"{rev:.1f} revisited poses an episode against {rev_f:.1f}, a median of {med:g} actions against "
            f"{med_f:g}, {100 * forced:.0f} % forced captures against {100 * forced_f:.0f} %")
    if rev > rev_f and (med > med_f or forced > forced_f):
        verdict = "loops, as Sec. 4 predicts of an agent without memory"
    elif med < med_f and rev <= rev_f:
        verdict = "stops too early rather than loops"
    elif rev > rev_f:
        verdict = "revisits more poses but does not run longer: it retraces its steps, then stops"
    elif med > med_f or forced > forced_f:
        verdict = "runs longer without revisiting more poses: it searches further rather than loops"
    else:
        verdict = "goes about as the full agent does on these counts"
    n = min(int(memoryless.get("episodes", 0)), int(full.get("episodes", 0)))
    few = f" ({n} episodes each: a small sample)" if 0 < n < 20 else ""
    return f"From the same starts, the memoryless agent {verdict}: {nums}{few}."

# ------------------------------------------------------------------------------ the grid
def open_grid(cfg: AblationConfig, out, resume: bool = False, overwrite: bool = False):
    """The grid's folder (:class:`autophoto.runs.RunDir`, ``ablate.json``): a folder that holds
    a grid needs ``resume`` with the same configuration (differences listed) or ``overwrite``."""
    from ..runs import RunDir

    run = RunDir(out, cfg.to_json(), resume=resume, overwrite=overwrite, marks=("ablate.json",),
                 owned=("ablate.json", "table3.json", "table3.md", "eval", "*-s[0-9]*"), what="ablation grid",
                 must_resume=True)
    stored = None
    if run.resuming:
        from .._io import read_json

        stored = read_json(Path(out) / "ablate.json", "record of an ablation grid (ablate.json)")
    if stored is not None:  # read as this version reads it (an earlier version's flat form migrated)
        try:
            stored = AblationConfig.from_json(stored).to_json()
        except (TypeError, ValueError, AttributeError, KeyError):
            pass  # compared as it is (and then differs)
    run.check_config(stored=stored, ignore=("variants",), made_with="another ablation configuration")
    return run


def ablate(cfg: AblationConfig, out, only: Sequence[str] | None = None, resume: bool = False,
           overwrite: bool = False, bank_cache=BANK_CACHE, progress: bool = True, device: str = "cpu",
           scorer=None, workers: int = 1, threads: int | None = None) -> dict:
    """Run (or continue) the grid's points (``only``: those variants), then write and return
    :func:`table3` of every point finished so far. ``scorer``: the aesthetic model as a Scorer
    (default: ``cfg.weights``, else the shipped model). ``workers`` > 1 runs that many points at
    once, each in a process of its own with ``threads`` threads (default: the cores shared out);
    on our 2-core CPU two single-threaded workers train 1.6x as many steps a second as one
    process with both threads (``autophoto bench train``)."""
    from ..runs import write_json

    only = list(only or [])
    bad = [v for v in only if v not in cfg.variants]
    if bad:
        raise InputError(f"--only {', '.join(bad)}: not in this grid's variants ({', '.join(cfg.variants)})")
    for variant, seed in cfg.points():  # a bad setting or preset fails now, before any folder is made
        agent_config(cfg, variant, seed)
    scorer = scorer or _scorer(cfg)  # a missing or foreign aesthetic model too
    run = open_grid(cfg, out, resume=resume, overwrite=overwrite)
    run.prepare(reclaim=("eval",))
    write_json(Path(out) / "ablate.json", cfg.to_json())
    todo = [(v, sd) for v, sd in cfg.points() if not only or v in only]
    if workers > 1 and len(todo) > 1:
        _run_parallel(cfg, todo, out, workers, threads, bank_cache=bank_cache, progress=progress, device=device)
        return write_table3(cfg, out)
    for variant, seed in todo:
        run_point(cfg, variant, seed, out, scorer=scorer, bank_cache=bank_cache, progress=progress, device=device)
    return write_table3(cfg, out)


def _worker_init(threads: int) -> None:
    """A grid worker process: ``threads`` threads for torch and llvmpipe; it dies with its parent."""
    from .._proc import limit_threads, set_death_signal

    set_death_signal()
    limit_threads(threads)


def _run_point_quiet(cfg: AblationConfig, variant: str, seed: int, out: str, bank_cache, device: str) -> str:
    run_point(cfg, variant, seed, out, bank_cache=bank_cache, progress=False, device=device)
    return point_name(variant, seed)


def _run_parallel(cfg: AblationConfig, todo, out, workers: int, threads: int | None, bank_cache, progress: bool,
                  device: str) -> None:
    """Run the ``todo`` points on ``workers`` processes (each takes the next point when it is
    done with one); the progress bar counts every running point's checkpointed steps. A failed
    point does not stop the others; the failures are raised together at the end, by name."""
    import os
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from multiprocessing import get_context

    from .._progress import tqdm

    threads = int(threads or max(1, (os.cpu_count() or 1) // workers))
    names = [point_name(v, sd) for v, sd in todo]
    budget = sum(agent_config(cfg, v, sd).total_steps for v, sd in todo)
    failed, bug = {}, None
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init,
                             initargs=(threads,)) as pool, \
            tqdm(total=budget, desc=f"ablate x{workers}", unit="step", disable=not progress) as bar:
        pending = {pool.submit(_run_point_quiet, cfg, v, sd, str(out), bank_cache, device): n
                   for (v, sd), n in zip(todo, names)}
        done_names = []
        while pending:
            finished, _ = wait(pending, timeout=30, return_when=FIRST_COMPLETED)
            for f in finished:
                name = pending.pop(f)
                try:
                    f.result()
                    done_names.append(name)
                except Exception as e:  # noqa: BLE001 - reported with its point's name below
                    failed[name] = f"{type(e).__name__}: {e}"
                    if bug is None and not isinstance(e, (AutoPhotoError, OSError)):
                        bug = e  # not an error the user can fix: raised below with its traceback
            steps = sum(min(_steps_done(Path(out) / n), agent_config(cfg, v, sd).total_steps)
                        for (v, sd), n in zip(todo, names))
            bar.update(steps - bar.n)
            bar.set_postfix_str(f"{len(done_names)} of {len(names)} points done", refresh=False)
    if failed:
        what = ("ablation points failed: " + "; ".join(f"{n}: {m}" for n, m in failed.items())
                + " (fix the cause and rerun with --resume: finished points are kept)")
        if bug is not None:
            raise RuntimeError(what) from bug
        raise OperationError(what)


def _learning_curve(run: Path) -> list[dict]:
    from ..agents.ppo import read_progress

    try:
        rows = read_progress(run)
    except (OSError, ValueError):
        return []
    keep = ("steps", "success_rate", "ep_length")
    return [{k: r[k] for k in keep if k in r} for r in rows]


def table3(cfg: AblationConfig, out) -> dict:
    """Every finished point's Table II rows, per variant and family: success ± SE, median steps,
    forced-capture rate, better-than-initial rate, mean score gain, mean distance from the start
    (m), every episode's length (``episode_steps``), the moves of all its episodes (``moves``:
    :func:`~autophoto.evaluation.protocol.move_counts`), and the learning curve; the variants with a second seed also get the spread of the
    seeds' success rates. The paper's row is beside each."""
    from .protocol import load_results, move_counts, summarize

    rows = {}
    for variant, seed in cfg.points():
        path = Path(out) / "eval" / f"{point_name(variant, seed)}.json"
        if not path.is_file():
            continue
        res = load_results(path)
        recs = res["episodes"]["autophoto"]
        fams = {}
        for fam in sorted({r["family"] for r in recs}):
            mine = [r for r in recs if r["family"] == fam]
            # the summary, plus what the figures need: every episode's length and its moves
            fams[fam] = {**summarize(mine), "episode_steps": [int(r["steps"]) for r in mine],
                         "moves": move_counts(mine)}
        row = rows.setdefault(variant, {"label": VARIANTS[variant].label, "removes": VARIANTS[variant].removes,
                                        "paper": PAPER_TABLE_III["success_pct"].get(variant), "seeds": {}})
        row["seeds"][str(seed)] = {"families": fams,
                                   "learning_curve": _learning_curve(Path(out) / point_name(variant, seed))}
    for row in rows.values():
        seeds = list(row["seeds"].values())
        row["families"] = seeds[0]["families"]  # the grid's main seed first
        if len(seeds) > 1:
            row["seed_spread"] = {f: float(np.std([s["families"][f]["success_rate"] for s in seeds if
                                                   f in s["families"]], ddof=1)) for f in row["families"]}
    return {"kind": TABLE3_KIND, "config": cfg.to_json(), "citation": PAPER_TABLE_III["citation"],
            "variants": rows}


def _cell(row: Mapping, fam: str) -> str:
    s = row["families"].get(fam)
    if s is None:
        return "-"
    spread = row.get("seed_spread", {}).get(fam)
    extra = f" (seeds ± {100 * spread:.1f})" if spread is not None else ""
    return f"{100 * s['success_rate']:.1f} ± {100 * s['success_se']:.1f}{extra}"


def table3_markdown(t3: Mapping) -> str:
    """Table III as markdown: our success ± SE per family beside the paper's, median steps,
    forced captures, distance walked, headings looked at and success against the scene-wide
    threshold (each "apartments / lofts")."""
    fams = ("apartments", "lofts")
    head = ("| variant | apartments (%) | lofts (%) | paper: Gibson / Replica | median steps | forced (%) | "
            "from start (m) | headings seen | above scene-wide tau (%) |")
    lines = [head, "|:---|:---:|:---:|:---:|:---:|:---:|:---:|:---:|:---:|"]
    for name in VARIANTS:
        row = t3["variants"].get(name)
        if row is None:
            continue
        f = row["families"]
        paper = row.get("paper") or {}
        pcell = " / ".join(f"{paper[x][0]:.1f} ± {paper[x][1]:.1f}" for x in fams if x in paper) or "-"
        med = " / ".join(f"{f[x]['median_steps']:g}" for x in fams if x in f)
        forced = " / ".join(f"{100 * f[x]['forced_capture_rate']:.0f}" for x in fams if x in f)
        dist = " / ".join(f"{f[x]['mean_distance_m']:.2f}" for x in fams if x in f)
        wide = " / ".join(f"{100 * f[x]['success_scene_rate']:.0f}" if f[x].get("success_scene_rate") is not None
                          else "-" for x in fams if x in f)
        label = row["label"] if name != "full" else f"**{row['label']}**"
        lines.append(f"| {label} | {_cell(row, 'apartments')} | {_cell(row, 'lofts')} | {pcell} | {med} | {forced} | "
                     f"{dist} | {_headings(f, fams)} | {wide} |")
    return "\n".join(lines)


def _headings(f: Mapping, fams) -> str:
    return " / ".join(f"{f[x]['mean_headings']:.1f}" if f[x].get("mean_headings") is not None else "-"
                      for x in fams if x in f)


def table3_seeds_markdown(t3: Mapping) -> str:
    """The variants trained at more than one seed (:data:`SPREAD_VARIANTS`), one row a seed:
    success ± SE per family, median steps and headings seen, so that the seed-to-seed spread
    (the ``seeds ±`` of Table III) can be read off its rows."""
    fams = ("apartments", "lofts")
    lines = ["| variant | training seed | apartments (%) | lofts (%) | median steps | headings seen |",
             "|:---|:---:|:---:|:---:|:---:|:---:|"]
    for name in VARIANTS:
        row = t3["variants"].get(name)
        if row is None or len(row.get("seeds", {})) < 2:
            continue
        for seed, s in sorted(row["seeds"].items(), key=lambda kv: int(kv[0])):
            f = s["families"]
            cells = [f"{100 * f[x]['success_rate']:.1f} ± {100 * f[x]['success_se']:.1f}" if x in f else "-"
                     for x in fams]
            med = " / ".join(f"{f[x]['median_steps']:g}" for x in fams if x in f)
            lines.append(f"| {row['label']} | {seed} | {cells[0]} | {cells[1]} | {med} | {_headings(f, fams)} |")
    return "\n".join(lines)


def table3_drops(t3: Mapping) -> dict:
    """Each variant's difference from the full model of the same table, per family: ours in
    success points ± the SE of a difference of two independent rates, ``sqrt(SE_1^2 + SE_2^2)``
    (and ``z``, the difference in those SEs), beside the paper's difference (Gibson for
    apartments, Replica for lofts). ``{variant: {family: {"ours", "se", "z", "paper"}}}``;
    empty without a full row."""
    full = t3["variants"].get("full")
    if full is None:
        return {}
    paper = PAPER_TABLE_III["success_pct"]
    out = {}
    for name in VARIANTS:
        row = t3["variants"].get(name)
        if row is None or name == "full":
            continue
        cells = {}
        for fam in ("apartments", "lofts"):
            a, b = row["families"].get(fam), full["families"].get(fam)
            if a is None or b is None:
                continue
            d = 100 * (a["success_rate"] - b["success_rate"])
            se = 100 * float(np.hypot(a["success_se"], b["success_se"]))
            cells[fam] = {"ours": d, "se": se, "z": d / se if se else float("nan"),
                          "paper": paper[name][fam][0] - paper["full"][fam][0]}
        out[name] = cells
    return out


def table3_drops_markdown(t3: Mapping) -> str:
    """:func:`table3_drops` as markdown: one row a variant, ours ± SE beside the paper's, per family."""
    lines = ["| variant | apartments: ours | apartments: paper (Gibson) | lofts: ours | lofts: paper (Replica) |",
             "|:---|:---:|:---:|:---:|:---:|"]
    for name, cells in table3_drops(t3).items():
        row = []
        for fam in ("apartments", "lofts"):
            c = cells.get(fam)
            row += [f"{c['ours']:+.1f} ± {c['se']:.1f}", f"{c['paper']:+.1f}"] if c else ["-", "-"]
        lines.append(f"| {t3['variants'][name]['label']} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def load_shipped_table3(path=None) -> dict | None:
    """The shipped Table III (:data:`SHIPPED_TABLE3`, checked against its card first), or the
    Table III at ``path`` (an ``autophoto ablate`` folder's ``table3.json``, or a shipped-style
    ``.gz``), as :func:`table3` returns it; None where there is none. JSON only; a file that is
    not a Table III is refused."""
    from ..cards import load_results_file

    t3, path = load_results_file(path, SHIPPED_TABLE3)
    if t3 is None:
        return None
    if not isinstance(t3, dict) or not isinstance(t3.get("variants"), dict) or "config" not in t3:
        raise InputError(f"{path} is not a Table III (no 'variants' and 'config'); write one with `autophoto ablate`")
    return t3


def write_table3(cfg: AblationConfig, out) -> dict:
    """:func:`table3` written to ``out/table3.json`` and ``out/table3.md`` (atomically)."""
    from ..runs import write_json, write_text

    t3 = table3(cfg, out)
    write_json(Path(out) / "table3.json", t3)
    write_text(Path(out) / "table3.md", table3_markdown(t3) + "\n")
    return t3


__all__ = ["ABLATION_STEPS", "SPREAD_VARIANTS", "VARIANTS", "Variant", "AblationConfig", "agent_config",
           "train_point", "evaluate_point", "run_point", "ablate", "table3", "table3_markdown", "write_table3",
           "point_name", "open_grid", "SHIPPED_TABLE3", "TABLE3_KIND", "load_shipped_table3", "SHIPPED_AGENT_VARIANTS",
           "shipped_agent_path", "point_agent", "table3_drops", "table3_drops_markdown", "table3_seeds_markdown",
           "QUICK_AGENT", "quick_grid", "build_banks", "NotebookGrid", "notebook_table3", "recorded_behaviour",
           "memory_reading"]
