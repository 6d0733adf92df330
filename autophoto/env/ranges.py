"""The range of a numeric configuration field, said once and checked the same way everywhere.

:data:`autophoto.env.config.RANGES` holds one :class:`Range` per numeric field of EnvConfig (and
``reward.<field>`` of its RewardConfig): the dataclasses check their values against it, so the
Python API and the command line (``--env.tau-k 0``) refuse a value outside it the same way.

    >>> Range(1, 10_000, integer=True).describe()
    'an integer in [1, 10000]'
    >>> Range(0, 1, open_lo=True).describe()
    'a number in (0, 1]'
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from ..constants import MAX_SEED
from ..errors import InputError


@dataclass(frozen=True)
class Range:
    """``lo <= value <= hi`` (``lo < value`` with ``open_lo``); ``integer``: an int, never a bool."""

    lo: float
    hi: float
    integer: bool = False
    open_lo: bool = False

    def __str__(self) -> str:
        return f"{'(' if self.open_lo else '['}{_num(self.lo)}, {_num(self.hi)}]"

    def describe(self) -> str:
        return f"{'an integer' if self.integer else 'a number'} in {self}"

    def contains(self, value) -> bool:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral if self.integer else numbers.Real):
            return False
        v = float(value)
        return math.isfinite(v) and (self.lo < v if self.open_lo else self.lo <= v) and v <= self.hi

    def check(self, name: str, value) -> None:
        """ValueError ``'NAME must be an integer in [LO, HI], got VALUE'`` unless ``value`` is in range."""
        if not self.contains(value):
            raise InputError(f"{name} must be {self.describe()}, got {value!r}")


def _num(v) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:g}"


#: every seed of the project (a scene's, a start state's, a training run's)
SEED = Range(0, MAX_SEED, integer=True)

__all__ = ["Range", "SEED", "check_workers"]


def check_workers(n_envs, workers) -> tuple[int, int]:
    """``(n_envs, workers)`` when the environments split evenly over the workers, else a
    ValueError that names the problem and the fix."""
    for name, v in (("n_envs", n_envs), ("env_workers", workers)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
            raise InputError(f"{name} must be an integer >= 1, got {v!r}")
    n_envs, workers = int(n_envs), int(workers)
    if workers > n_envs or n_envs % workers:
        ok = ", ".join(str(w) for w in range(1, n_envs + 1) if n_envs % w == 0)
        raise InputError(f"{n_envs} environments do not split evenly over {workers} env workers: give "
                         f"--env-workers one of {ok} (a divisor of n_envs)")
    return n_envs, workers
