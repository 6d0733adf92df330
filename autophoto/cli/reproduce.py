"""``autophoto reproduce``: the whole chain from nothing, into one folder (``make reproduce``)."""

import dataclasses
import os
from pathlib import Path
from typing import Literal

from ..errors import InputError
from ..reproduce import DEFAULT_ROOT, STAGES
from ._base import Command, check_out


@dataclasses.dataclass(frozen=True)
class Reproduce(Command):
    """the whole chain from nothing (data, models, agent, Tables I-III, study) into one folder, resumable.

    Every stage skips what is done and resumes what is partial.
    """

    plan: bool = False
    """only print the stages, what exists already under --root, their durations on our CPU and the total"""
    root: str = DEFAULT_ROOT
    """the output folder of every stage"""
    only: tuple[Literal[tuple(s.name for s in STAGES)], ...] | None = None
    """run (or plan) these stages only"""

    def run(self) -> int:
        from .. import reproduce as R

        if self.plan:
            print(R.format_plan(R.plan(self.root, only=self.only), self.root))
            return 0
        R.check_root(Path(self.root))  # a folder of the user's is refused first
        if os.environ.get("AUTOPHOTO_QUICK") == "1":
            raise InputError("AUTOPHOTO_QUICK=1 shrinks every recipe, and the chain makes the full-size results (its "
                             "stages check the recipes' configurations): unset it, or use --plan")
        check_out(self.root, "--root", "dir")
        return R.run(self.root, only=self.only)
