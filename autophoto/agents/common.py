"""What every photographer (learned agent or baseline) shares: step budgets and the episode API.

A *method* photographs one episode of an ``AutoPhotoEnv`` in ``mode='eval'`` that has just been
reset to a start state::

    info = method.run_episode(env, budget, rng)

It moves with ``env.step`` (effective actions, counted in ``env.t``), may look ahead with
``env.peek`` (a probe: no state change), and ends with CAPTURE (``env.step(CAPTURE_ACTION)``);
the returned dict is the env's final ``info`` plus ``probes`` (looks ahead taken) and
``budget_actions`` (actions charged against the budget under its rule).

Budget rules (paper Sec. 6.2: "16 steps, the median episode length of the learned agent"; the
paper is ambiguous on whether Greedy's probes and undos count):

* ``moves``: ``limit`` effective moves; probes and undos are free (counted and reported).
* ``actions``: ``limit`` actions in all; a probe costs 2 (the move and its undo).

The final CAPTURE is never charged. The learned agents are not budget-limited (their own
CAPTURE decides, with the env's cap of 100 actions).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..constants import BASELINE_BUDGET_STEPS, CAPTURE_ACTION
from ..errors import InputError

BUDGET_RULES = ("moves", "actions")


@dataclass
class Budget:
    """Counts what a baseline spends. ``rule``: 'moves' or 'actions'; ``limit``: 16 (paper)."""

    rule: str = "moves"
    limit: int = BASELINE_BUDGET_STEPS
    moves: int = 0
    probes: int = 0

    def __post_init__(self):
        if self.rule not in BUDGET_RULES:
            raise InputError(f"unknown budget rule {self.rule!r}; use one of {', '.join(BUDGET_RULES)}")
        if isinstance(self.limit, bool) or not isinstance(self.limit, int) or self.limit < 0:
            raise InputError(f"budget limit must be an integer >= 0, got {self.limit!r}")

    @property
    def spent(self) -> int:
        """Actions charged so far under this rule."""
        return self.moves + (2 * self.probes if self.rule == "actions" else 0)

    @property
    def left(self) -> int:
        return self.limit - self.spent

    def can_move(self, n: int = 1) -> bool:
        return self.spent + n <= self.limit

    def can_probe(self, n: int = 1) -> bool:
        """Room for ``n`` probes (and their undos) under this rule."""
        return self.rule == "moves" or self.spent + 2 * n <= self.limit

    def fresh(self) -> Budget:
        return Budget(self.rule, self.limit)


def move(env, action: int, budget: Budget):
    """Take one effective move and charge it; returns the env's step tuple."""
    if not budget.can_move():
        raise RuntimeError(f"budget exhausted ({budget.spent}/{budget.limit} under rule {budget.rule!r})")
    budget.moves += 1
    return env.step(action)


def probe(env, action: int, budget: Budget):
    """Look at where ``action`` leads without taking it: ``(pose, score, collided)``."""
    if not budget.can_probe():
        raise RuntimeError(f"budget exhausted ({budget.spent}/{budget.limit} under rule {budget.rule!r})")
    budget.probes += 1
    return env.peek(action)


def capture(env, budget: Budget) -> dict:
    """End the episode with CAPTURE; the env's final info plus the budget's counts."""
    _, _, term, trunc, info = env.step(CAPTURE_ACTION)
    if not (term or trunc):
        raise RuntimeError("CAPTURE did not end the episode")
    info = dict(info)
    info.update(probes=budget.probes, budget_actions=budget.spent, budget_rule=budget.rule, budget_limit=budget.limit)
    return info


def check_scorer(agent, scorer) -> None:
    """Refuse to run ``agent`` on features of another aesthetic model than the one it was
    trained on (its observations would mean something else). Agents of unknown origin pass."""
    want = getattr(agent, "scorer_hash", None)
    if want is not None and str(want) != str(scorer.hash):
        hint = _shipped_model_hint(str(want))
        raise InputError(f"the agent {getattr(agent, 'name', '?')!r} was trained on the features of aesthetic model "
                         f"{want}, but this run scores with {scorer.hash}; use the aesthetic weights it was trained "
                         f"with{hint}, or retrain it on these (`autophoto train --preset cpu --out DIR`)")


def _shipped_model_hint(scorer_hash: str) -> str:
    """`` (the shipped model, PATH)`` when ``scorer_hash`` is the shipped aesthetic model's, else
    empty (read only to word an error)."""
    from ..aesthetics.model import Scorer, load_weights
    from ..paths import SHIPPED_AESTHETIC

    try:
        if Scorer(load_weights(SHIPPED_AESTHETIC)).hash == scorer_hash:
            return f" (the shipped model, {SHIPPED_AESTHETIC.name})"
    except (OSError, ValueError):
        pass
    return ""


__all__ = ["Budget", "BUDGET_RULES", "move", "probe", "capture", "check_scorer"]
