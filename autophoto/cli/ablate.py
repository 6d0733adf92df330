"""``autophoto ablate``: Table III, the ablation variants trained and evaluated (a resumable grid)."""

import dataclasses
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import tyro

from ..agents.config import PRESETS
from ..evaluation.ablate import ABLATION_STEPS, VARIANTS, AblationConfig
from ..paths import BANK_CACHE
from ._base import Command, Int


def grid_default(argv: list[str]) -> AblationConfig:
    """The grid whose agent is ``--agent.preset``'s (default cpu) at the grid's step budget."""
    from ._base import preset_of

    name = preset_of([a.replace("--agent.preset", "--preset") for a in argv], PRESETS)
    return AblationConfig(agent=dataclasses.replace(PRESETS[name], total_steps=ABLATION_STEPS))


@dataclasses.dataclass(frozen=True)
class Ablate(Command):
    """Table III: train and evaluate the ablation variants (resumable grid).

    The options after the grid's own are the fields of its AblationConfig: `--agent.*`, the
    AgentConfig every point starts from (`--agent.preset` picks its defaults, at the grid's step
    budget; `--agent.env.*` the environment every point trains and is evaluated in), the second
    training seed, the aesthetic model and the evaluation's protocol.
    """

    out: str
    """the grid's folder: a run per variant and seed, eval/, table3.*"""
    grid: Annotated[AblationConfig, tyro.conf.arg(name="")] = AblationConfig()
    only: tuple[Literal[tuple(VARIANTS)], ...] | None = None
    """run these variants only"""
    resume: bool = False
    """continue the grid in --out (the same configuration)"""
    overwrite: bool = False
    """delete the grid in --out and start again"""
    bank_cache: str = BANK_CACHE
    device: str = "cpu"
    workers: Int(1, 64) = 1
    """points run at once, a process each, the cores shared out (2 on a 2-core CPU: 1.6x the steps a second, `autophoto bench train`)"""

    OUTPUTS: ClassVar[dict] = {"out": "dir", "bank_cache": "dir"}

    @classmethod
    def default_for(cls, argv: list[str]):
        return Ablate(out=tyro.MISSING, grid=grid_default(argv))

    def run(self) -> int:
        from ..evaluation.ablate import ablate, table3_markdown

        t3 = ablate(self.grid, self.out, only=self.only, resume=self.resume, overwrite=self.overwrite,
                    bank_cache=self.bank_cache, device=self.device, workers=self.workers)
        print(table3_markdown(t3))
        print(f"table III: {(Path(self.out) / 'table3.json').resolve()} ({len(t3['variants'])} of "
              f"{len(self.grid.variants)} variants evaluated)")
        return 0
