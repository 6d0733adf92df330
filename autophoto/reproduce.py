"""The whole chain from nothing, as one resumable driver: ``make reproduce`` /
``autophoto reproduce [--plan] [--root DIR] [--only STAGE ...]``.

Every stage is one ``autophoto`` command (:data:`STAGES`, in chain order): the pretraining (the
synthetic sets of the homes' frozen first looks, made by the data generator's own entry, and the
aesthetic and VEN-like models trained on them), then the synthetic AVA-like and CPC-like sets,
the two models fine-tuned on them, Table I, the view banks, the agent, the imitation policy,
Table II at the paper's 100 episodes a scene, the preference study, Table III, and the
aesthetics loss ablation. Everything goes under one
output root (default ``runs/reproduce``), and each stage reads the earlier stages' outputs from
it (the agent trains on the root's aesthetic model and the root's view banks, never the shipped
ones), so nothing in ``runs/`` or in the shipped ``autophoto/weights`` is ever written.

:func:`plan` says, for each stage, what its outputs under the root are: ``done`` (every output
there, its recorded configuration the one the stage asks for), ``partial (resumes)`` (a run was
started; the stage's command continues it, with its resume flag), ``partial (restarts)`` (the
command cannot continue it: it starts that part again), ``missing``, ``stale: <what differs>``
(a recorded configuration field differs, or a stage it depends on was remade after it), or
``not built yet``; with the stage's duration as measured on our 2-core CPU and where that number
comes from. It reads a few JSON files and file times, nothing heavy.

:func:`run` runs the stages in order: a done stage is skipped, a partial one resumed, a missing one
run. A stale stage is refused, never overwritten and never redone beside the old outputs: the
later stages read fixed paths under the root, so a second copy would leave them reading one or
the other; the message names the field and the folder to delete (or another ``--root``). A stage
that fails stops the chain, naming the stage and the command that reruns (and resumes) it.
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ._io import mark_folder
from .aesthetics.loss_ablation import LOSS_ABLATION_ITERS, LOSS_VARIANTS, LossAblationConfig
from .cards import read_card
from .errors import InputError, StageError  # noqa: F401 - StageError re-exported
from .paths import RETIRED_AT, WEIGHTS_DIR
from .runs import check_own_folder, config_diff

DEFAULT_ROOT = "runs/reproduce"
LOG_FILE = "reproduce.jsonl"  # one JSON line per stage run: command, exit status, wall time

# The scenes the stages use (autophoto.world.scenes.SPLITS; tests/test_reproduce.py checks them):
TRAIN_SCENES = tuple(range(32))  # the cpu agent's and imitation's training apartments (0-31 of apartments/train)
TEST_APARTMENTS = tuple(range(1000, 1020))  # apartments/test
TEST_LOFTS = tuple(range(2000, 2018))  # lofts/test
#: Table III's grid points (autophoto.evaluation.ablate.AblationConfig().points(); checked by the tests)
ABLATION_POINTS = ("no-score-diff-exploration-s0", "no-score-diff-s0", "no-exploration-s0", "no-lstm-s0",
                   "last-layer-s0", "five-actions-s0", "full-s0", "full-s1", "no-lstm-s1")

#: the pretrained models (the frozen first looks' sets), the start of every fine-tune
PRE_AESTHETIC = "{root}/pretrain/ours/aesthetic-cpu.pt"
PRE_VEN = "{root}/pretrain/ven/aesthetic-cpu-ven.pt"
AESTHETIC = "{root}/aesthetics/ours/aesthetic-cpu.pt"  # the root's aesthetic model, read by every later stage
VEN = "{root}/aesthetics/ven/aesthetic-cpu-ven.pt"
BANKS = "{root}/banks"
#: the pretraining sets' generator: the data generator's own entry (the only place the frozen
#: first looks are asked for), not a command of the CLI
DATAGEN = ("-m", "autophoto.aesthetics.datagen")


@dataclass(frozen=True)
class Stage:
    """One step of the chain.

    ``argv``: the ``autophoto`` command (without the program name), ``{root}`` standing for the
    output root. ``outputs``: paths under the root (shell patterns allowed, each must match) that
    are all there when the stage is done; ``partial``: paths whose presence means a run was
    started. ``config_files`` (JSON, under the root; ``config_key`` the object inside them, None
    for the whole file) record the configuration the outputs were made with; ``config`` (a
    mapping, or a function of the root) is what those fields must be. ``resume_args`` are added
    to ``argv`` to continue a partial run (``resumable``: whether the command can continue one at
    all). ``duration_s``: the stage's wall time on our 2-core CPU, ``source`` where that number
    comes from (``estimated``: part of it is an estimate, not a measurement). ``built``: False
    for a stage whose command does not exist yet."""

    name: str
    argv: tuple[str, ...]
    outputs: tuple[str, ...]
    what: str = ""
    partial: tuple[str, ...] = ()
    config_files: tuple[str, ...] = ()
    config_key: str | None = None
    config: Mapping | Callable[[str], Mapping] | None = None
    # a stored configuration as this version reads it (e.g. an earlier version's flat agent
    # config migrated to the nested one) before it is compared; None: as stored
    read_config: Callable[[Mapping], Mapping] | None = None
    depends: tuple[str, ...] = ()
    resume_args: tuple[str, ...] = ()
    resumable: bool = True
    duration_s: float | None = None
    source: str = ""
    estimated: bool = False
    built: bool = True

    def command(self, root) -> list[str]:
        """``argv`` with the root filled in."""
        return [a.format(root=_norm(root)) for a in self.argv]

    def expected_config(self, root) -> dict | None:
        cfg = self.config(_norm(root)) if callable(self.config) else self.config
        return None if cfg is None else json.loads(json.dumps(dict(cfg), default=str))


def _norm(root) -> str:
    return os.path.normpath(str(root))


def _agent_json(d: Mapping) -> dict:
    """An agent's stored config (either form) as this version writes it."""
    from .agents.ppo import AgentConfig

    try:
        return json.loads(json.dumps(AgentConfig.from_json(dict(d)).to_json()))
    except (TypeError, ValueError, AttributeError):
        return dict(d)  # unreadable: compared as stored (and then differs)


def _imitation_json(d: Mapping) -> dict:
    """An imitation run's stored config (either form) as this version writes it."""
    from .agents.imitation import ImitationConfig

    try:
        return json.loads(json.dumps(ImitationConfig.from_json(dict(d)).to_json()))
    except (TypeError, ValueError, AttributeError):
        return dict(d)


def _card_config(name: str, read_config: Callable[[Mapping], Mapping] | None = None,
                 **paths: str) -> Callable[[str], dict]:
    """The ``config`` of the shipped artifact card ``weights/NAME`` (the run that made the shipped
    artifact), read when needed (through ``read_config``: a card of an earlier version's flat form
    migrated); ``paths``: config fields that name a file, set to the root's file instead (a
    fine-tune starts from the root's model, not from the shipped one)."""
    def read(root: str) -> dict:
        cfg = dict(read_card(WEIGHTS_DIR / name).config)
        cfg = dict(read_config(cfg)) if read_config is not None else cfg
        cfg.update({k: v.format(root=root) for k, v in paths.items()})
        return cfg

    return read


def _table2_config(root: str, env_kwargs: Mapping | None = None) -> dict:
    scenes = [["apartments", s] for s in TEST_APARTMENTS] + [["lofts", s] for s in TEST_LOFTS]
    return {"protocol": "autophoto-eval-v1", "scenes": scenes, "episodes_per_scene": 100, "seed": 0,
            "budget_limit": 16, "bank_size": 2000, "size": 128, "env_kwargs": dict(env_kwargs or {})}


def _ablate_config(root: str) -> dict:
    """The ``ablate.json`` that ``autophoto ablate --agent.preset cpu --weights ROOT/...`` writes."""
    from .evaluation.ablate import AblationConfig

    return AblationConfig(weights=AESTHETIC.format(root=root)).to_json()  # the cpu preset's grid


def _ablation_json(d: Mapping) -> dict:
    """A grid's stored config (either form) as this version writes it."""
    from .evaluation.ablate import AblationConfig

    try:
        return json.loads(json.dumps(AblationConfig.from_json(dict(d)).to_json()))
    except (TypeError, ValueError, AttributeError):
        return dict(d)


def _agent_config(root: str) -> dict:
    """The first part of the agent: the cpu preset, 400k steps."""
    from .agents import ppo

    return ppo.preset("cpu").to_json()


def _recipe_config(mode: str) -> dict:
    """The configuration a pretraining run of the cpu recipe records (``config.json``)."""
    import dataclasses

    from .aesthetics.recipe import recipe

    cfg = dataclasses.replace(recipe("cpu", False)["train"], mode=mode)
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def _banks(family: str, seeds, folder: str = "banks") -> tuple[str, ...]:
    return tuple(f"{folder}/{family}-{s}-*.npz" for s in seeds)


def _finetune(name: str, mode: str, init: str, card: str, start_stage: str, **kw) -> Stage:
    """A pretrained model of the root (``init``, made by ``start_stage``) fine-tuned on the root's
    training sets as the shipped ``card``'s model was: 1500 iterations, lr 3e-4, 50 warm-up iterations."""
    sub = "ours" if mode == "full" else "ven"
    weights = f"aesthetics/{sub}/aesthetic-cpu{'' if mode == 'full' else '-ven'}"
    return Stage(name, ("aesthetics", "train", "--preset", "cpu", "--out", "{root}/aesthetics",
                        "--mode", mode, "--data", "{root}/data", "--iterations", "1500", "--lr", "0.0003",
                        "--warmup", "50", "--init", init),
                 (f"{weights}.pt", f"{weights}.json"),
                 partial=(f"aesthetics/{sub}/checkpoint.pt", f"aesthetics/{sub}/config.json"),
                 config_files=(f"aesthetics/{sub}/config.json",), config=_card_config(card, init=init),
                 depends=(start_stage, "data-ava", "data-cpc"), resume_args=("--resume",), **kw)


_AES_CARD = "aesthetic-cpu.json (notes)"
_PRE_CARD = f"world 1's aesthetic-cpu.json at commit {RETIRED_AT} (notes)"
_BANK_TIME = "agents/ppo.py (cpu preset): 'the one-time view banks of its 32 training scenes (~17 s each)'"
STAGES: tuple[Stage, ...] = (
    # ---- pretraining: the first models, trained on sets of the homes' frozen first looks
    Stage("data-ava-pretrain", (*DATAGEN, "ava-like", "--out", "{root}/pretrain/data/ava-train", "--n", "6000",
                                "--split", "apartments/train", "--seed", "0", "--size", "128", "--world", "1"),
          ("pretrain/data/ava-train/meta.json",), what="the pretraining AVA-like set (6000 rated views, first looks)",
          partial=("pretrain/data/.autophoto-building-*.ava-train",),
          config_files=("pretrain/data/ava-train/meta.json",),
          config={"split": "apartments/train", "n": 6000, "seed": 0, "size": 128, "world": 1}, resumable=False,
          duration_s=150, source="docs/results/table1.md: 'Data generation takes about 4 min' for both training "
                                 "sets, shared by the per-image times measured here (ava-like 19 ms, cpc-like 132 ms)"),
    Stage("data-cpc-pretrain", (*DATAGEN, "cpc-like", "--out", "{root}/pretrain/data/cpc-train", "--n", "500",
                                "--split", "apartments/train", "--seed", "0", "--width", "192", "--height", "144",
                                "--world", "1"),
          ("pretrain/data/cpc-train/meta.json",),
          what="the pretraining CPC-like set (500 wide views x 24 scored crops, first looks)",
          partial=("pretrain/data/.autophoto-building-*.cpc-train",),
          config_files=("pretrain/data/cpc-train/meta.json",),
          config={"split": "apartments/train", "n": 500, "seed": 0, "size": [192, 144], "hfov_deg": 115.0,
                  "n_crops": 24, "n_annotators": 6, "world": 1}, resumable=False,
          duration_s=90, source="as data-ava-pretrain (cpc-like 132 ms an image)"),
    Stage("aesthetic-pretrain", ("aesthetics", "train", "--preset", "cpu", "--out", "{root}/pretrain", "--data",
                                 "{root}/pretrain/data", "--mode", "full"),
          ("pretrain/ours/aesthetic-cpu.pt", "pretrain/ours/aesthetic-cpu.json"),
          what="the pretrained aesthetic model (4500 iterations, rank + similarity + exposure losses)",
          partial=("pretrain/ours/checkpoint.pt", "pretrain/ours/config.json"),
          config_files=("pretrain/ours/config.json",), config=lambda root: _recipe_config("full"),
          depends=("data-ava-pretrain", "data-cpc-pretrain"), resume_args=("--resume",),
          duration_s=4500 * 0.72, source=f"{_PRE_CARD}: 0.72 s an iteration alone on our CPU x 4500 iterations"),
    Stage("ven-pretrain", ("aesthetics", "train", "--preset", "cpu", "--out", "{root}/pretrain", "--data",
                           "{root}/pretrain/data", "--mode", "ven"),
          ("pretrain/ven/aesthetic-cpu-ven.pt", "pretrain/ven/aesthetic-cpu-ven.json"),
          what="the pretrained VEN-like model (same backbone, CPC-like crops only, ranking loss only)",
          partial=("pretrain/ven/checkpoint.pt", "pretrain/ven/config.json"),
          config_files=("pretrain/ven/config.json",), config=lambda root: _recipe_config("ven"),
          depends=("data-ava-pretrain", "data-cpc-pretrain"), resume_args=("--resume",),
          duration_s=4500 * 0.36, source=f"{_PRE_CARD}: 'alone: about 0.36 s an iteration' x 4500 iterations"),
    # ---- the chain: the pretrained models fine-tuned on the homes' sets, and everything after them
    Stage("data-ava", ("data", "ava-like", "--out", "{root}/data/ava-train", "--n", "6000", "--split",
                       "apartments/train", "--seed", "0", "--size", "128"),
          ("data/ava-train/meta.json",), what="the AVA-like training set (6000 rated views)",
          partial=("data/.autophoto-building-*.ava-train",), config_files=("data/ava-train/meta.json",),
          config={"split": "apartments/train", "n": 6000, "seed": 0, "size": 128}, resumable=False,
          duration_s=150, source="as data-ava-pretrain"),
    Stage("data-cpc", ("data", "cpc-like", "--out", "{root}/data/cpc-train", "--n", "500", "--split",
                       "apartments/train", "--seed", "0", "--width", "192", "--height", "144"),
          ("data/cpc-train/meta.json",), what="the CPC-like training set (500 wide views x 24 scored crops)",
          partial=("data/.autophoto-building-*.cpc-train",), config_files=("data/cpc-train/meta.json",),
          config={"split": "apartments/train", "n": 500, "seed": 0, "size": [192, 144], "hfov_deg": 115.0,
                  "n_crops": 24, "n_annotators": 6}, resumable=False,
          duration_s=90, source="as data-cpc-pretrain"),
    _finetune("aesthetic", "full", PRE_AESTHETIC, "aesthetic-cpu.json", "aesthetic-pretrain",
              what="the aesthetic model: the pretrained one fine-tuned for 1500 iterations on the training sets",
              duration_s=2084.9, source="aesthetic-cpu.json: train_wall_s 2085 (a CPU shared with other jobs)"),
    _finetune("ven", "ven", PRE_VEN, "aesthetic-cpu-ven.json", "ven-pretrain",
              what="the VEN-like model: the pretrained one fine-tuned for 1500 iterations (crops only)",
              duration_s=578.2, source="aesthetic-cpu-ven.json: train_wall_s 578"),
    Stage("table1", ("aesthetics", "evaluate", "--weights", AESTHETIC, "--ven", VEN, "--data", "{root}/data",
                     "--split", "test", "--json", "{root}/table1/test.json"),
          ("table1/test.json",), what="Table I on held-out apartments/test sets (generated in ROOT/data)",
          depends=("aesthetic", "ven"), duration_s=120, estimated=True,
          source="estimate, not measured: the held-out sets (1500 + 120 images) at the data stages' rates, "
                 "and about 8000 images a model at 3.5 ms (docs/guide.md, Aesthetics)"),
    Stage("table1-lofts", ("aesthetics", "evaluate", "--weights", AESTHETIC, "--ven", VEN, "--data", "{root}/data",
                           "--split", "lofts", "--json", "{root}/table1/lofts.json"),
          ("table1/lofts.json",), what="Table I on lofts/test sets (the unseen family)",
          depends=("aesthetic", "ven"), duration_s=120, estimated=True, source="as table1 (an estimate)"),
    Stage("banks-train", ("bank", "build", "--split", "apartments/train", "--max-scenes", "32", "--n", "2000",
                          "--cache", BANKS, "--weights", AESTHETIC),
          _banks("apartments", TRAIN_SCENES), what="view banks (2000 views) of the 32 training apartments",
          depends=("aesthetic",), duration_s=32 * 17, source=_BANK_TIME),
    Stage("banks-test", ("bank", "build", "--split", "apartments/test", "--n", "2000", "--cache", BANKS,
                         "--weights", AESTHETIC),
          _banks("apartments", TEST_APARTMENTS), what="view banks of the 20 apartments/test homes",
          depends=("aesthetic",), duration_s=20 * 17, source="20 scenes x ~17 s a bank (agents/ppo.py, cpu preset)"),
    Stage("banks-lofts", ("bank", "build", "--split", "lofts/test", "--n", "2000", "--cache", BANKS,
                          "--weights", AESTHETIC),
          _banks("lofts", TEST_LOFTS), what="view banks of the 18 lofts/test homes",
          depends=("aesthetic",), duration_s=18 * 17, source="18 scenes x ~17 s a bank (agents/ppo.py, cpu preset)"),
    Stage("agent", ("train", "--preset", "cpu", "--out", "{root}/agent", "--weights", AESTHETIC, "--bank-cache",
                    BANKS),
          ("agent/final.pt",), what="the agent, first part (the cpu recipe's 400k steps)",
          partial=("agent/checkpoints/latest.pt", "agent/config.json"), config_files=("agent/config.json",),
          config=_agent_config, read_config=_agent_json, depends=("aesthetic", "banks-train"),
          resume_args=("--resume",),
          duration_s=400_384 * 2173 / 200_704, estimated=True,
          source="the second part's measured rate (200,704 steps in 2173 s, its run state) x 400k steps; the "
                 "shipped first part took longer, over three sessions on a CPU shared at times"),
    Stage("agent-ft", ("train", "--preset", "cpu", "--out", "{root}/agent-ft", "--weights", AESTHETIC,
                       "--init-from", "{root}/agent/final.pt", "--total-steps", "200000", "--bank-cache", BANKS),
          ("agent-ft/final.pt",), what="the AutoPhoto agent: 200k more steps from the first part (600k in all, "
                                       "the budget chosen on apartments/val)",
          partial=("agent-ft/checkpoints/latest.pt", "agent-ft/config.json"), config_files=("agent-ft/config.json",),
          config=_card_config("agent-cpu.json", _agent_json, init_from="{root}/agent/final.pt"),
          read_config=_agent_json,
          depends=("agent",), resume_args=("--resume",), duration_s=2173,
          source="agent-cpu.json's run: 200,704 steps in 2173 s"),
    Stage("imitation", ("imitation", "train", "--preset", "cpu", "--out", "{root}/imitation", "--weights", AESTHETIC,
                        "--bank-cache", BANKS),
          ("imitation/imitation.pt", "imitation/imitation.json"),
          what="the imitation baseline (2000 Greedy demonstrations, behaviour cloning)",
          partial=("imitation/config.json", "imitation/demos.npz", "imitation/bc_checkpoint.pt"),
          config_files=("imitation/config.json",), config=_card_config("imitation-cpu.json", _imitation_json),
          read_config=_imitation_json,
          depends=("aesthetic", "banks-train"),  # it continues its own run: no flag
          duration_s=541 + 45, source="imitation-cpu.json: data.generation_s 541 + training_s 45"),
    Stage("table2", ("evaluate", "--split", "apartments/test", "--split", "lofts/test", "--episodes-per-scene",
                     "100", "--agent", "{root}/agent-ft/final.pt", "--imitation", "{root}/imitation/imitation.pt",
                     "--weights", AESTHETIC, "--bank-cache", BANKS, "--checkpoint", "{root}/eval/ck", "--json",
                     "{root}/eval/table2.json", "--figures", "{root}/eval"),
          ("eval/table2.json",), what="Table II: every method from the same 100 starts in each unseen home",
          partial=("eval/ck.moves.json", "eval/ck.actions.json"),
          config_files=("eval/table2.json", "eval/ck.moves.json", "eval/ck.actions.json"), config_key="config",
          config=_table2_config, depends=("agent-ft", "imitation", "banks-test", "banks-lofts"),
          # continued by its --checkpoint, which the command always passes
          duration_s=3 * 3600, estimated=True,
          source="notebooks/src/05_baselines_evaluation.py: the full run takes 'about 3 h on our 2-core CPU, "
                 "most of it Greedy's probes'"),
    Stage("study", ("study", "--results", "{root}/eval/table2.json", "--json", "{root}/eval/study.json",
                    "--bank-cache", BANKS),
          ("eval/study.json",), what="the simulated preference study (64 pairs, 46 participants)",
          config_files=("eval/study.json",),
          config={"method": "autophoto", "n_pairs": 64, "n_participants": 46, "seed": 0, "careless_rate": 0.4},
          depends=("table2",), duration_s=20, source="measured: 20 s for the shipped agent's study"),
    Stage("table3", ("ablate", "--agent.preset", "cpu", "--out", "{root}/ablate", "--weights", AESTHETIC,
                     "--bank-cache", BANKS, "--workers", "2"),
          ("ablate/table3.json",) + tuple(f"ablate/eval/{p}.json" for p in ABLATION_POINTS),
          what="Table III: 7 ablation variants (+ a second seed of two), 150k steps each, evaluated at 20 "
               "episodes a scene",
          partial=("ablate/ablate.json",), config_files=("ablate/ablate.json",), config=_ablate_config,
          read_config=_ablation_json,
          depends=("aesthetic", "banks-train", "banks-test", "banks-lofts"), resume_args=("--resume",),
          duration_s=round((493 + 9 * 4) * 60 / 2), estimated=True,
          source="measured for the shipped Table III (150,528 steps a point): the nine points' training took "
                 "28-70 min each, 493 min in all (each point's progress.csv, time/wall_minutes), two at a time "
                 "(--workers 2), beside other work for part of it; plus about 4 min to evaluate each (760 "
                 "episodes; the evaluate bar, not recorded in a file), so part of it is an estimate"),
    Stage("aes-loss-ablation", ("aesthetics", "ablate-loss", "--preset", "cpu", "--out", "{root}/loss-ablation",
                                "--data", "{root}/data"),
          ("loss-ablation/loss_ablation.json",) + tuple(f"loss-ablation/{v}/aesthetic-cpu.pt" for v in LOSS_VARIANTS),
          what="the aesthetic model's loss ablation: rank only, rank + sim, rank + expo, the full loss and two "
               "other lambdas, each from scratch at 1500 iterations on the training sets, Table I on val, test "
               "and lofts",
          partial=("loss-ablation/loss_ablation.json", "loss-ablation/*/checkpoint.pt"),
          config_files=("loss-ablation/loss_ablation.json",), config_key="config",
          config=lambda root: LossAblationConfig().to_json(),
          depends=("data-ava", "data-cpc"), resume_args=("--resume",),
          duration_s=len(LOSS_VARIANTS) * (LOSS_ABLATION_ITERS * 0.72 + 120), estimated=True,
          source=f"{_PRE_CARD}: 0.72 s an iteration alone x 1500 iterations x 6 variants; plus an estimate of "
                 "~2 min for each variant's Table I on three held-out splits (measured on the ~2x slower AMD "
                 "machine: 2303 s for rank + sim alone, loss-ablation.gz)"),
)


# ------------------------------------------------------------------------------ states
def _matches(root: Path, pattern: str) -> list[Path]:
    if any(c in pattern for c in "*?["):
        return sorted(root.glob(pattern))
    p = root / pattern
    return [p] if p.exists() else []


def _newest(paths) -> float | None:
    times = []
    for p in paths:
        try:
            times.append(p.stat().st_mtime)
        except OSError:
            pass
    return max(times) if times else None


def _stage_config_diff(stage: Stage, root: Path) -> str | None:
    """What differs between the stage's recorded configurations and the one it asks for (None:
    nothing), e.g. ``"agent/config.json: total_steps 1000 stored, 400000 expected"``."""
    want = stage.expected_config(root) if stage.config_files else None
    if want is None:
        return None
    for name in stage.config_files:
        path = root / name
        if not path.is_file():
            continue
        try:
            got = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            return f"{name} is not readable JSON ({e})"
        if stage.config_key is not None:
            got = got.get(stage.config_key) if isinstance(got, dict) else None
        if not isinstance(got, dict):
            return f"{name} holds no configuration{f' ({stage.config_key!r})' if stage.config_key else ''}"
        if stage.read_config is not None:
            got = dict(stage.read_config(got))
        diff = config_diff(got, want, keys=list(want))
        diff += [(k, None, v) for k, v in want.items() if v is None and k not in got]  # absent vs a stored null
        if diff:
            shown = "; ".join(f"{k} {'absent' if k not in got else _short(old)} stored, {_short(new)} expected"
                              for k, old, new in diff[:3])
            more = f"; and {len(diff) - 3} more field(s)" if len(diff) > 3 else ""
            return f"{name}: {shown}{more}"
    return None


def _short(v) -> str:
    s = json.dumps(v, default=str)
    return s if len(s) <= 160 else s[:157] + "..."


def stage_state(stage: Stage, root, stages: Sequence[Stage] = STAGES) -> str:
    """``done``, ``partial (resumes)``, ``partial (restarts)``, ``missing``, ``stale: <what
    differs>`` or ``not built yet`` (see the module docstring)."""
    root = Path(_norm(root))
    if not stage.built:
        return "not built yet"
    found = [_matches(root, p) for p in stage.outputs]
    started = [m for p in stage.partial for m in _matches(root, p)]
    mine = [m for ms in found for m in ms] + started
    if not mine:
        return "missing"
    diff = _stage_config_diff(stage, root)
    if diff:
        return f"stale: {diff}"
    state = "done" if all(found) else "partial (resumes)" if stage.resumable else "partial (restarts)"
    if state == "partial (restarts)":
        return state  # what it left is discarded: it starts again from the inputs as they are now
    by_name = {s.name: s for s in stages}
    own = _newest(mine)
    for dep in stage.depends:
        d = by_name.get(dep)
        t = _newest([m for p in d.outputs for m in _matches(root, p)]) if d is not None else None
        if t is not None and own is not None and t > own:
            return f"stale: older than the outputs of {dep} (remade since)"
    return state


def _select(stages: Sequence[Stage], only) -> list[Stage]:
    if not only:
        return list(stages)
    names = [s.name for s in stages]
    bad = [n for n in only if n not in names]
    if bad:
        raise InputError(f"unknown stage(s) {', '.join(bad)}; the stages are {', '.join(names)}")
    return [s for s in stages if s.name in set(only)]


def plan(root=DEFAULT_ROOT, only=None, stages: Sequence[Stage] = STAGES) -> list[dict]:
    """One row a stage (chain order; ``only``: those stages): ``stage``, ``state``, ``duration_s``
    (None: unknown), ``estimated``, ``source``, ``depends``, ``command`` (the autophoto argv, with
    the resume flag when it would be resumed) and ``what``."""
    rows = []
    for s in _select(stages, only):
        state = stage_state(s, root, stages)
        argv = s.command(root) + (list(s.resume_args) if state == "partial (resumes)" else [])
        rows.append({"stage": s.name, "state": state, "duration_s": s.duration_s, "estimated": s.estimated,
                     "source": s.source, "depends": list(s.depends), "command": argv, "what": s.what})
    return rows


def format_duration(seconds: float | None) -> str:
    if seconds is None:
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    minutes = seconds / 60
    if minutes < 10:
        return f"{minutes:.1f} min"
    if minutes < 90:
        return f"{minutes:.0f} min"
    h, m = divmod(round(minutes), 60)
    return f"{h} h {m} min"


def total_s(rows_or_stages) -> float:
    """The summed duration of the stages (or plan rows) whose duration is known."""
    return float(sum((r["duration_s"] if isinstance(r, Mapping) else r.duration_s) or 0 for r in rows_or_stages))


def format_plan(rows: Sequence[Mapping], root=DEFAULT_ROOT) -> str:
    """The plan as text: a line a stage (state, duration on our CPU, what it makes), its command and
    where its duration comes from; then the total and what is left to run."""
    root = _norm(root)
    width = max(len(r["stage"]) for r in rows)
    swidth = max(len(r["state"]) if not r["state"].startswith("stale") else 5 for r in rows)
    lines = [f"autophoto reproduce: {len(rows)} stages into {root}/ (durations: our 2-core CPU; ~ partly "
             "estimated)", ""]
    for i, r in enumerate(rows, 1):
        t = ("~" if r["estimated"] else "") + format_duration(r["duration_s"])
        state = r["state"]
        head = f"{i:2d}. {r['stage']:<{width}}  {t:>11}  "
        if state.startswith("stale"):
            lines.append(f"{head}{'STALE':<{swidth}}  {r['what']}")
            lines.append(f"      {state}")
        else:
            lines.append(f"{head}{state:<{swidth}}  {r['what']}")
        lines.append(f"      $ {shown(r['command'])}")
        lines.append(f"      time: {r['source']}")
    known = [r for r in rows if r["duration_s"] is not None]
    unknown = [r["stage"] for r in rows if r["duration_s"] is None]
    left = [r for r in known if r["state"] != "done"]
    done = sum(r["state"] == "done" for r in rows)
    lines.append("")
    lines.append(f"total: {format_duration(total_s(known))} on our 2-core CPU"
                 + (f" (without {', '.join(unknown)}: no duration)" if unknown else "")
                 + f"; {done} of {len(rows)} stages done, {format_duration(total_s(left))} left to run")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ running
#: how a stage's command runs: the autophoto entry point of this interpreter, in a process of its own
_MAIN = "import sys; from autophoto.cli import main; sys.exit(main())"


def shown(argv: Sequence[str]) -> str:
    """A stage's command as a shell line: ``autophoto ARGV``, or ``python -m MODULE ...``."""
    if list(argv[:1]) == ["-m"]:
        return f"python {shlex.join(argv)}"
    return f"autophoto {shlex.join(argv)}"


def execute(argv: Sequence[str]) -> int:
    """Run ``autophoto ARGV`` (``-m MODULE ...``: that module) in a child process and return its exit status. A Ctrl-C reaches the
    child too (it saves its checkpoint and exits 130); this waits for it, and only a second
    Ctrl-C ends it (SIGTERM; a third: SIGKILL)."""
    head = list(argv[:1]) == ["-m"]
    proc = subprocess.Popen([sys.executable, *argv] if head else [sys.executable, "-c", _MAIN, *argv])
    interrupts = 0
    while True:
        try:
            return proc.wait()
        except KeyboardInterrupt:
            interrupts += 1
            if interrupts == 2:
                proc.terminate()
            elif interrupts > 2:
                proc.kill()


def _rerun_hint(stage: Stage, root: str) -> str:
    return f"autophoto reproduce --root {shlex.quote(root)} --only {stage.name}"


def _log(root: Path, record: dict) -> None:
    try:
        root.mkdir(parents=True, exist_ok=True)
        with open(root / LOG_FILE, "a", encoding="utf-8") as f:
            f.write(json.dumps(record) + "\n")
    except OSError:
        pass  # a log we cannot write is no reason to stop the chain


def run(root=DEFAULT_ROOT, only=None, stages: Sequence[Stage] = STAGES,
        execute: Callable[[Sequence[str]], int] = execute, echo: Callable[[str], None] | None = None) -> int:
    """Run the chain (``only``: those stages, whose other dependencies must be done) into ``root``:
    skip a done stage, resume a partial one, run a missing one; refuse a stale one (before
    anything runs when it is stale already); stop at the first failure with a
    :class:`StageError`. Returns 0; a Ctrl-C in a stage raises KeyboardInterrupt once its command
    has saved what it saves."""
    echo = echo or (lambda s: print(s, flush=True))
    root_s = _norm(root)
    root_p = Path(root_s)
    selected = _select(stages, only)
    by_name = {s.name: s for s in stages}
    names = {s.name for s in selected}
    check_root(root_p)
    for s in selected:  # refusals before any work
        if only and not s.built:
            raise StageError(f"stage {s.name} is not built yet ({s.source}); its command would be: "
                             f"{shown(s.command(root_s))}")
        state = stage_state(s, root_s, stages)
        if state.startswith("stale"):
            raise StageError(_stale_message(s, state, root_s))
        for dep in s.depends:
            if dep not in names and dep in by_name and stage_state(by_name[dep], root_s, stages) != "done":
                raise StageError(f"stage {s.name} needs {dep}, which is not done "
                                 f"({stage_state(by_name[dep], root_s, stages)}); run it first: "
                                 f"{_rerun_hint(by_name[dep], root_s)}, or the whole chain: "
                                 f"autophoto reproduce --root {shlex.quote(root_s)}")
    mark_folder(root_p, "reproduce root")
    not_built = []
    for i, s in enumerate(selected, 1):
        head = f"[{i}/{len(selected)}] {s.name}"
        state = stage_state(s, root_s, stages)
        if state == "not built yet":
            not_built.append(s)
            echo(f"{head}: not built yet, skipped ({s.source})")
            continue
        if state == "done":
            echo(f"{head}: done, skipped")
            continue
        if state.startswith("stale"):
            raise StageError(_stale_message(s, state, root_s))
        for dep in s.depends:
            if dep in by_name and stage_state(by_name[dep], root_s, stages) != "done":
                raise StageError(f"stage {s.name} needs {dep}, which is not done; run it first: "
                                 f"{_rerun_hint(by_name[dep], root_s)}")
        argv = s.command(root_s) + (list(s.resume_args) if state == "partial (resumes)" else [])
        how = {"missing": "running", "partial (resumes)": "resuming", "partial (restarts)": "restarting"}[state]
        echo(f"{head}: {how} ({format_duration(s.duration_s)} on our CPU): {shown(argv)}")
        t0 = time.monotonic()
        rc = execute(argv)
        wall = time.monotonic() - t0
        _log(root_p, {"stage": s.name, "command": shlex.split(shown(argv)), "state_before": state, "exit": rc,
                      "wall_s": round(wall, 1), "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
        if rc == 130:
            echo(f"{head}: interrupted after {format_duration(wall)}; `autophoto reproduce --root {root_s}` "
                 "(or make reproduce) resumes it")
            raise KeyboardInterrupt
        if rc != 0:
            raise StageError(f"stage {s.name} failed (exit status {rc}) after {format_duration(wall)}: "
                             f"{shown(argv)}; the chain stopped there. Fix what it reported, then rerun it "
                             f"with {_rerun_hint(s, root_s)} (it resumes where it can), or the rest of the chain "
                             f"with autophoto reproduce --root {shlex.quote(root_s)}")
        after = stage_state(s, root_s, stages)
        if after != "done":
            missing = [p for p in s.outputs if not _matches(root_p, p)]
            raise StageError(f"stage {s.name}: its command finished but the stage is {after}"
                             + (f" (missing: {', '.join(missing[:5])})" if missing else "")
                             + f"; rerun it with {_rerun_hint(s, root_s)}")
        echo(f"{head}: done in {format_duration(wall)}")
    left = f"; not built yet: {', '.join(s.name for s in not_built)}" if not_built else ""
    what = f"stage(s) {', '.join(s.name for s in selected)}" if only else "the chain"
    echo(f"{what}: done in {root_s}/{left}")
    return 0


def check_root(root: Path) -> None:
    """Refuse a ``--root`` that holds files autophoto did not make (a root of an earlier autophoto,
    which did not mark its folders, is known by its log)."""
    if root.is_dir() and (root / LOG_FILE).is_file():
        return
    check_own_folder(root, "reproduce root", flag="--root")


def _stale_message(stage: Stage, state: str, root: str) -> str:
    folders = {Path(p).parent for p in stage.outputs}
    folders = {f for f in folders if not any(o != f and o in f.parents for o in folders)}  # outermost only
    paths = sorted(str(Path(root) / f) for f in folders)
    return (f"stage {stage.name} is {state}. Its outputs are neither overwritten nor redone beside them (the later "
            f"stages read them from fixed paths): delete {' '.join(paths)} to redo the stage, or run the chain into "
            "another --root")


__all__ = ["check_root", "Stage", "STAGES", "DEFAULT_ROOT", "StageError", "plan", "run", "stage_state", "format_plan",
           "format_duration", "total_s", "execute"]
