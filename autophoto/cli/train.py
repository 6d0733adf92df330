"""``autophoto train`` (the AutoPhoto agent) and ``autophoto agent export | import`` (SB3 zips)."""

import dataclasses
from pathlib import Path
from typing import Annotated, ClassVar

import tyro

from ..agents.config import CPU, PRESETS, AgentConfig
from ..errors import InputError
from ..paths import BANK_CACHE
from ._base import Command, Float, Int, preset_of, refuse_existing, scorer_of


@dataclasses.dataclass(frozen=True)
class Train(Command):
    """train the AutoPhoto agent (RecurrentPPO on the batched env).

    The options after the run's own are the fields of the preset's AgentConfig (`--preset`
    picks their defaults: cpu, 32 training homes and 400k steps; paper-cpu, every training home
    and the paper's 1.5 M steps with the cpu update, a checkpoint kept every 100k; paper, the
    paper's run, for a GPU), `--env.*` those of its EnvConfig.
    """

    out: str
    """the run's folder (config, progress, checkpoints, final.pt)"""
    agent: Annotated[AgentConfig, tyro.conf.arg(name="")] = CPU
    resume: bool = False
    """continue from OUT/checkpoints/latest.pt"""
    overwrite: bool = False
    """delete the run already in OUT and train afresh"""
    weights: str | None = None
    """aesthetic model; unset: the shipped model"""
    bank_cache: str = BANK_CACHE
    """the view banks' folder"""
    device: str = "auto"
    """where the learner runs (auto, cpu, cuda)"""
    ray: str | None = None
    """the env workers as Ray actors (pip install 'autophoto[ray]'): local, a Ray instance started here with this machine's cores (ports on 127.0.0.1, stopped at the end); or the address of a running cluster (auto, HOST:PORT, ray://HOST:PORT)"""
    worker_cpus: Int(1, 1024, none=True) = None
    """threads of each env worker, the CPUs each Ray actor declares; unset: the cores / W"""
    worker_gpus: Float(0, 64) = 0.0
    """GPUs each Ray actor declares; its aesthetic model runs there (with --ray)"""

    OUTPUTS: ClassVar[dict] = {"out": "dir", "bank_cache": "dir"}

    @classmethod
    def default_for(cls, argv: list[str]):
        for i, a in enumerate(argv):
            if a == "--ray" and (i + 1 == len(argv) or argv[i + 1].startswith("-")):
                raise InputError("--ray takes where the Ray actors run: `--ray local` (a Ray instance started here, "
                                 "stopped at the end) or a running cluster's address (auto, HOST:PORT, ray://HOST:PORT)")
        return Train(out=tyro.MISSING, agent=PRESETS[preset_of(argv, PRESETS)])

    def placement(self):
        """Where the env workers run (``--ray``, ``--worker-cpus``, ``--worker-gpus``); None: as always."""
        if self.ray is None and self.worker_cpus is None and not self.worker_gpus:
            return None
        from ..env.workers import Placement

        return Placement(ray=self.ray, cpus=self.worker_cpus, gpus=self.worker_gpus)

    def run(self) -> int:
        from ..agents import ppo

        model, state = ppo.train(self.agent, self.out, resume=self.resume, scorer=scorer_of(self.weights),
                                 bank_cache=self.bank_cache, device=self.device, overwrite=self.overwrite,
                                 placement=self.placement())
        print(f"trained {model.num_timesteps} steps in {state['wall_s'] / 60:.1f} min -> {Path(self.out) / 'final.pt'}")
        return 0


@dataclasses.dataclass(frozen=True)
class Export(Command):
    """write an agent as an SB3 zip that RecurrentPPO.load opens"""

    out: str
    """the .zip to write"""
    agent: str | None = None
    """agent file; unset: the shipped agent"""

    OUTPUTS: ClassVar[dict] = {"out": "file"}

    def run(self) -> int:
        from ..agents.ppo import export_sb3

        refuse_existing(self.out)
        out = export_sb3(self.agent, self.out)
        print(f"SB3 zip for RecurrentPPO.load: {Path(out).resolve()} (autophoto itself reads agent files, not zips)")
        return 0


@dataclasses.dataclass(frozen=True)
class Import(Command):
    """an SB3 zip's policy (read through its policy.pth tensors only) as an agent file"""

    zip: str
    """the SB3 zip"""
    out: str
    """the .pt agent file to write"""
    scorer_hash: str | None = None
    """the aesthetic model whose features it was trained on"""

    OUTPUTS: ClassVar[dict] = {"out": "file"}

    def run(self) -> int:
        from ..agents.network import read_sb3_policy, save_agent_file

        refuse_existing(self.out)
        out = save_agent_file(read_sb3_policy(self.zip), self.out, scorer_hash=self.scorer_hash)
        print(f"agent file (tensors + JSON spec): {Path(out).resolve()}")
        return 0
