"""``autophoto imitation train``: the Imitation Learning baseline."""

import dataclasses
from pathlib import Path
from typing import Annotated, ClassVar

import tyro

from ..agents.config import IMITATION_PRESETS, ImitationConfig
from ..paths import BANK_CACHE
from ._base import Command, preset_of, scorer_of


@dataclasses.dataclass(frozen=True)
class Train(Command):
    """Greedy demonstrations that beat tau, then behaviour cloning (resumable).

    The options after the run's own are the fields of the preset's ImitationConfig (`--preset`
    picks their defaults: cpu, 2000 demonstrations of the cpu agent's 32 training homes; paper, the
    paper's 17K of every training home), `--env.*` those of the env the demonstrations are recorded in.
    """

    out: str
    """the run's folder (demonstrations, checkpoint, imitation.pt and its card)"""
    imitation: Annotated[ImitationConfig, tyro.conf.arg(name="")] = IMITATION_PRESETS["cpu"]
    weights: str | None = None
    """aesthetic model; unset: the shipped model"""
    bank_cache: str = BANK_CACHE

    OUTPUTS: ClassVar[dict] = {"out": "dir", "bank_cache": "dir"}

    @classmethod
    def default_for(cls, argv: list[str]):
        return Train(out=tyro.MISSING, imitation=IMITATION_PRESETS[preset_of(argv, IMITATION_PRESETS)])

    def run(self) -> int:
        from ..agents.imitation import imitation_recipe

        path = imitation_recipe(self.out, scorer=scorer_of(self.weights), bank_cache=self.bank_cache,
                                command=self.invocation(), config=self.imitation)
        print(f"imitation policy: {Path(path).resolve()} (card beside it)")
        return 0
