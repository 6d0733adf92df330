"""Training the aesthetic model (paper Sec. 5 and 6.1).

Each iteration draws a batch of pairs from the CPC-like or the AVA-like set with equal
probability (Sec. 6.1), and minimises

    L = 0.6 l_rank(s1, s2) + 0.4 (0.875 l_sim(s) + 0.125 l_expo(s)),  s uniform in {s1, s2}

(:func:`autophoto.aesthetics.losses.aesthetic_loss_step`). The ``ven`` mode is the
VEN-like baseline of Table I: the same backbone, CPC-like crops only, ranking loss only.

Optimiser and schedule (the paper gives neither): AdamW, peak learning rate 1e-3, weight
decay 1e-4, 100 warm-up iterations then cosine decay to 2 % of the peak. We train from
scratch (no ImageNet weights offline) on a few thousand iterations instead of the paper's
210 k, so an adaptive optimiser that converges quickly from random init is the right
tool; the cosine tail lets the scores settle, which the robustness term (small score
changes under minimal crops) needs.

Checkpoints (model, optimiser, both random generators, the log) are written atomically
every ``checkpoint_every_s`` seconds and ``checkpoint_every`` iterations; ``resume=True``
continues from the last one and gives the same weights as an uninterrupted run. A folder that
already holds a run is never trained over silently: without ``resume`` it is refused
(:class:`RunExistsError`) unless ``overwrite=True``, which deletes the old run first.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from .._io import atomic_write
from ..cards import SCHEMA as CARD_SCHEMA
from ..cards import plain_json, write_card
from ..constants import AES_BATCH_SIZE, AES_LAMBDA, AES_LAMBDA_EXPO, AES_LAMBDA_SIM, AES_TRAIN_ITERS
from ..errors import InputError, MissingFileError, RunExistsError, load_error  # noqa: F401 - re-exported
from ..runs import CONFIG_FILE, VERSIONS_FILE, RunDir, write_text
from ..versions import versions
from .losses import AestheticLoss, aesthetic_loss_step, rank_loss
from .model import get_preset, make_model, preprocess, save_weights

CKPT_FORMAT = "autophoto-aesthetic-train-v1"


@dataclass(frozen=True)
class TrainConfig:
    """The aesthetic model's training recipe (Sec. 6.1): preset, iterations, pairs per batch, learning-rate
    schedule, loss mode and weights, seed and checkpointing; recorded in every run's config and card.
    Frozen: ``dataclasses.replace`` makes a variant (and checks it)."""
    preset: str = "cpu"
    iterations: int = 2000
    batch_pairs: int = AES_BATCH_SIZE  # Sec. 6.1: batch size 32
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup: int = 100
    final_lr_frac: float = 0.02
    seed: int = 0
    mode: str = "full"  # 'full' (ours) | 'ven' (CPC crops only, rank loss only)
    p_cpc: float = 0.5  # Sec. 6.1: each batch from CPC or AVA with equal probability
    checkpoint_every: int = 250
    checkpoint_every_s: float = 120.0
    log_every: int = 10
    threads: int | None = None
    # Not in the paper: random horizontal flips of each image. The simulated rater is
    # symmetric under them (label preserving), so they double the effective data.
    hflip: bool = True
    # Not in the paper: start from the weights of a saved model (a path; read as tensors, and a
    # shipped file is checked against its card's SHA-256) instead of a fresh initialisation:
    # fine-tuning, e.g. the pretrained model on the sets of the homes' current looks. None: from scratch.
    init: str | None = None
    # The loss weights of eq. 3 (Sec. 5): L = lam rank + (1 - lam) (lam_sim sim + lam_expo expo).
    # The paper's values; the loss ablation (aesthetics.loss_ablation) changes them.
    lam: float = AES_LAMBDA
    lam_sim: float = AES_LAMBDA_SIM
    lam_expo: float = AES_LAMBDA_EXPO

    def __post_init__(self):
        if self.mode not in ("full", "ven"):
            raise InputError(f"mode must be 'full' or 'ven', got {self.mode!r}")
        for name in ("lam", "lam_sim", "lam_expo"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= float(v) <= 1.0:
                raise InputError(f"{name} must be a number in [0, 1] (a weight of eq. 3), got {v!r}")
        get_preset(self.preset)
        if self.iterations < 1 or self.batch_pairs < 1:
            raise InputError("iterations and batch_pairs must be >= 1")


# Recipes. `cpu`: sized to train in <= 60 minutes on our 2-core machine (measured: 0.72 s an
# iteration alone on the machine, so 4500 iterations take ~54 min; see the card of
# autophoto/weights/aesthetic-cpu.pt). 4500 rather than 3000 iterations: at 3000 the furnished-view
# Spearman stopped at 0.825, and neither a linear probe nor constant-lr fine-tuning moved it; the
# longer cosine schedule reaches 0.853. `paper`: the paper's configuration, for a GPU.
RECIPES = {
    "cpu": dict(train=TrainConfig(preset="cpu", iterations=4500, batch_pairs=16),
                data=dict(ava_n=6000, cpc_n=500, size=128, cpc_size=(192, 144))),
    "paper": dict(train=TrainConfig(preset="paper", iterations=AES_TRAIN_ITERS, batch_pairs=AES_BATCH_SIZE,
                                    warmup=2000, checkpoint_every=5000),
                  data=dict(ava_n=50000, cpc_n=5000, size=256, cpc_size=(384, 288))),
}


def _init_from(model, cfg: TrainConfig) -> dict:
    """Load ``cfg.init``'s weights into ``model`` (same preset); returns what the card records."""
    from .._io import sha256_file
    from .model import load_weights

    path = Path(cfg.init)
    if not path.is_file():
        raise MissingFileError(f"init weights {path} not found; give the path of a saved aesthetic model "
                               "(e.g. autophoto/weights/aesthetic-cpu.pt) or init=None to train from scratch")
    src = load_weights(path)
    if (src.card or {}).get("config", {}).get("preset", cfg.preset) != cfg.preset:
        raise InputError(f"init weights {path} are of preset {src.card['config']['preset']!r}, not {cfg.preset!r}")
    model.load_state_dict(src.state_dict())  # copies into model's own tensors (their dtypes)
    return {"path": _portable(path), "sha256": sha256_file(path), "iterations": (src.card or {}).get("iterations")}


def _portable(path: Path) -> str:
    """``path`` as the card records it: relative to the package's parent folder for a file inside
    the package (``autophoto/weights/...``: the same on every machine), else as given."""
    from ..paths import PACKAGE_DIR

    try:
        return str(Path(path).resolve().relative_to(PACKAGE_DIR.parent))
    except ValueError:
        return str(path)


def lr_at(cfg: TrainConfig, it: int) -> float:
    if it < cfg.warmup:
        return cfg.lr * (it + 1) / cfg.warmup
    t = (it - cfg.warmup) / max(1, cfg.iterations - cfg.warmup)
    return cfg.lr * (cfg.final_lr_frac + (1 - cfg.final_lr_frac) * 0.5 * (1 + math.cos(math.pi * min(1.0, t))))


def _atomic_torch_save(obj, path: Path) -> None:
    atomic_write(path, lambda f: torch.save(obj, f))


def _rng_state(rng: np.random.Generator) -> dict:
    st = rng.bit_generator.state
    return {"bit_generator": st["bit_generator"], "state": str(st["state"]["state"]),
            "inc": str(st["state"]["inc"]), "has_uint32": int(st["has_uint32"]), "uinteger": int(st["uinteger"])}


def _set_rng_state(rng: np.random.Generator, d: dict) -> None:
    rng.bit_generator.state = {"bit_generator": d["bit_generator"],
                               "state": {"state": int(d["state"]), "inc": int(d["inc"])},
                               "has_uint32": int(d["has_uint32"]), "uinteger": int(d["uinteger"])}


def load_train_checkpoint(path: Path) -> dict:
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as e:
        raise InputError(f"{path} is not a readable training checkpoint ({load_error(e)}); start "
                         "again with --overwrite (without --resume)") from None
    if not isinstance(ck, dict) or ck.get("format") != CKPT_FORMAT:
        raise InputError(f"{path} is not an autophoto aesthetic training checkpoint; start again with "
                         "--overwrite (without --resume)")
    return ck


def weights_file(cfg: TrainConfig, out, weights_name: str | None = None) -> Path:
    """Where :func:`train` writes the weights of ``cfg`` in ``out`` (its card: the same stem, .json)."""
    return Path(out) / (weights_name or f"aesthetic-{cfg.preset}{'-ven' if cfg.mode == 'ven' else ''}.pt")


def run_files(weights: Path) -> list[Path]:
    """The files of a training run in ``weights.parent``: checkpoint, log, weights, card, and the
    run layer's config.json and versions.json."""
    out = weights.parent
    return [out / "checkpoint.pt", out / "train_log.csv", weights, weights.with_suffix(".json"), out / CONFIG_FILE,
            out / VERSIONS_FILE]


def open_run(weights: Path, config: dict | None = None, resume: bool = False, overwrite: bool = False) -> RunDir:
    """The run folder ``weights.parent`` (:class:`autophoto.runs.RunDir`): a run there (any of
    :func:`run_files`) needs ``resume`` (and its checkpoint.pt) or ``overwrite``."""
    out = weights.parent
    names = [f.name for f in run_files(weights)]
    return RunDir(out, config, resume=resume, overwrite=overwrite, marks=names, resumable=("checkpoint.pt",),
                  what="training run")


def check_run_dir(weights: Path, resume: bool = False, overwrite: bool = False) -> list[Path]:
    """Refuse to train over an existing run in ``weights.parent`` (like ``autophoto train``):
    without ``resume`` an existing run raises :class:`RunExistsError` unless ``overwrite``;
    ``resume`` needs its checkpoint. Returns the old run's files (those ``overwrite`` replaces)."""
    return open_run(weights, resume=resume, overwrite=overwrite).found


@dataclass
class TrainResult:
    """What :func:`train` returns: the run folder, the weights file, iterations done, wall time and the
    training log rows."""
    out: Path
    weights: Path
    iterations: int
    wall_s: float
    log: list = field(default_factory=list)


def train(cfg: TrainConfig, cpc, ava=None, out: str | Path = "runs/aesthetic", resume: bool = False,
          stop_after: int | None = None, progress: bool = True, device=None, card_extra: dict | None = None,
          weights_name: str | None = None, overwrite: bool = False) -> TrainResult:
    """Train with ``cfg`` on ``cpc`` (a CPCDataset) and ``ava`` (an AVADataset, not used
    in 'ven' mode). ``stop_after`` ends this call after that many iterations (a simulated
    interruption: the checkpoint is written, then the call returns). An existing run in
    ``out`` needs ``resume`` or ``overwrite`` (see :func:`check_run_dir`)."""
    from .._progress import tqdm

    out = Path(out)
    if cfg.mode == "full" and ava is None:
        raise InputError("mode 'full' needs an AVA-like set (ava=...); mode 'ven' trains on CPC crops only")
    weights = weights_file(cfg, out, weights_name)
    rundir = open_run(weights, dataclasses.asdict(cfg), resume, overwrite)
    rundir.prepare()  # the folder; a killed run's temporary files; the old run, for overwrite
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    preset = get_preset(cfg.preset)
    torch.manual_seed(cfg.seed)
    model = make_model(preset).to(device)
    init_card = None
    if cfg.init:
        init_card = _init_from(model, cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng(cfg.seed)
    loss_fn = AestheticLoss(lam=cfg.lam, lam_sim=cfg.lam_sim, lam_expo=cfg.lam_expo)
    ck_path = out / "checkpoint.pt"
    start, log, wall_before = 0, [], 0.0
    if rundir.resuming:
        ck = load_train_checkpoint(ck_path)
        try:
            saved = dataclasses.asdict(TrainConfig(**ck["config"]))
        except (TypeError, ValueError) as e:
            raise InputError(f"{ck_path} holds an unreadable configuration ({e}); start again with --overwrite "
                             "(without --resume)") from None
        rundir.check_config(saved, where=str(ck_path), made_with="a different configuration",
                         hint="use the same options, or another --out directory")
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        _set_rng_state(rng, ck["numpy_rng"])
        torch.set_rng_state(ck["torch_rng"])
        start, log, wall_before = int(ck["iteration"]), list(ck["log"]), float(ck["wall_s"])

    def save_ck(it, wall):
        if not saved_config:  # with this session's first checkpoint: config.json, versions.json
            rundir.write_config()
            saved_config.append(True)
        _atomic_torch_save({"format": CKPT_FORMAT, "config": dataclasses.asdict(cfg), "iteration": it,
                            "model": model.state_dict(), "optimizer": opt.state_dict(),
                            "numpy_rng": _rng_state(rng), "torch_rng": torch.get_rng_state(), "log": log,
                            "wall_s": wall}, ck_path)

    saved_config: list = []
    t0 = time.perf_counter()
    last_ck = t0
    end = cfg.iterations if stop_after is None else min(cfg.iterations, start + stop_after)
    model.train()
    bar = tqdm(range(start, end), desc=f"train {cfg.mode}/{cfg.preset}", disable=not progress, initial=start,
               total=cfg.iterations)
    run = {}
    for it in bar:
        for g in opt.param_groups:
            g["lr"] = lr_at(cfg, it)
        use_cpc = cfg.mode == "ven" or rng.random() < cfg.p_cpc
        pairs = (cpc if use_cpc else ava).sample_pairs(cfg.batch_pairs, rng)
        a = [p[0] for p in pairs]
        b = [p[1] for p in pairs]
        if cfg.hflip:
            flips = rng.random(2 * len(a)) < 0.5
            a = [np.ascontiguousarray(im[:, ::-1]) if f else im for im, f in zip(a, flips[: len(a)])]
            b = [np.ascontiguousarray(im[:, ::-1]) if f else im for im, f in zip(b, flips[len(a):])]
        if cfg.mode == "ven":
            x = torch.cat([preprocess(a, preset, device=device), preprocess(b, preset, device=device)])
            phi1, phi2 = model(x).split(len(a))
            total = rank_loss(phi1, phi2)
            parts = {"rank": float(total.detach())}
        else:
            total, parts, _ = aesthetic_loss_step(model, a, b, rng=rng, preset=preset, loss_fn=loss_fn, device=device)
        opt.zero_grad(set_to_none=True)
        total.backward()
        opt.step()
        for k, v in {"loss": float(total.detach()), **{k: float(v) for k, v in parts.items()}}.items():
            run[k] = run.get(k, 0.0) + v
        run["n"] = run.get("n", 0) + 1
        if (it + 1) % cfg.log_every == 0 or it + 1 == end:
            n = run.pop("n")
            row = {"iteration": it + 1, "lr": lr_at(cfg, it), "source": "mixed" if cfg.mode == "full" else "cpc",
                   **{k: v / n for k, v in run.items()}, "wall_s": wall_before + time.perf_counter() - t0}
            log.append(row)
            run = {}
            bar.set_postfix(loss=f"{row['loss']:.3f}")
        now = time.perf_counter()
        if (it + 1) % cfg.checkpoint_every == 0 or now - last_ck > cfg.checkpoint_every_s or it + 1 == end:
            save_ck(it + 1, wall_before + now - t0)
            last_ck = now
    bar.close()
    wall = wall_before + time.perf_counter() - t0
    _write_log(out / "train_log.csv", log)
    done = end >= cfg.iterations
    if done:
        card = {"schema": CARD_SCHEMA, "kind": "aesthetic", "mode": cfg.mode, "config": dataclasses.asdict(cfg), "iterations": end,
                **({"init": init_card} if init_card else {}),
                "train_wall_s": round(wall, 1), "device": str(device), "versions": versions(),
                "data": {"cpc": getattr(cpc, "describe", lambda: str(cpc))(),
                         "ava": getattr(ava, "describe", lambda: str(ava))() if ava is not None else None},
                "final_loss": log[-1] if log else None,
                "learning_curve": log[:: max(1, len(log) // 200)], **(card_extra or {})}
        card = plain_json(card, "card", allow_nan=True)  # what the file and its card both hold
        save_weights(model.cpu(), weights, card=card)
        write_card(weights, card)
    return TrainResult(out, weights, end, wall, log)


def _write_log(path: Path, log: list) -> None:
    if not log:
        return
    keys = sorted({k for r in log for k in r}, key=lambda k: (k != "iteration", k))
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    w.writerows(log)
    write_text(path, buf.getvalue())
