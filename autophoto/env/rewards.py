"""The paper's reward (Sec. 4), each term switchable for the ablations (Table III).

Move (any action but CAPTURE), the k-th move of an episode (t = k - 1):

    r = [phi(s_t+1) - phi(s_t)] + 0.1 * 0.9999**zeta - 0.005 * t

where zeta counts movement steps since training began. CAPTURE: +1 if phi(s_T) > tau,
else -1, and no other term.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..constants import (
    CAPTURE_FAILURE_REWARD,
    CAPTURE_SUCCESS_REWARD,
    EXPLORATION_DECAY,
    EXPLORATION_SCALE,
    TIME_PENALTY,
    TRUNCATION_REWARD,
)
from ..errors import InputError
from .ranges import Range

#: field -> its range (checked in ``__post_init__``; part of :data:`autophoto.env.config.RANGES`)
REWARD_RANGES = {"exploration_scale": Range(0, 100), "exploration_decay": Range(0, 1, open_lo=True),
                 "time_penalty_coef": Range(0, 100), "success": Range(-100, 100), "failure": Range(-100, 100),
                 "truncation": Range(-100, 100)}


@dataclass(frozen=True)
class RewardConfig:
    """Constants and switches. Table III ablations: ``score_diff=False`` ("w/o score diff"),
    ``exploration=False`` ("w/o exploration"), both ("w/o score diff and exploration")."""

    score_diff: bool = True
    """the score-difference term of a move's reward (off: the w/o score diff. ablation)"""
    exploration: bool = True
    """the exploration bonus, decaying with the moves taken so far (off: the w/o exploration ablation)"""
    time_penalty: bool = True
    """the per-step time penalty"""
    exploration_scale: float = EXPLORATION_SCALE
    """the exploration bonus's scale"""
    exploration_decay: float = EXPLORATION_DECAY
    """the bonus's decay per move counted"""
    time_penalty_coef: float = TIME_PENALTY
    """the time penalty per step"""
    success: float = CAPTURE_SUCCESS_REWARD
    """the reward of a CAPTURE that beats tau"""
    failure: float = CAPTURE_FAILURE_REWARD
    """the reward of a CAPTURE that does not"""
    truncation: float = TRUNCATION_REWARD
    """the reward when an episode reaches max_actions"""

    def __post_init__(self):
        for name, r in REWARD_RANGES.items():
            r.check(name, getattr(self, name))

    def move_terms(self, phi_prev: float, phi_next: float, zeta: int, t: int) -> dict[str, float]:
        """The three terms of a move; ``zeta`` = movement steps since training began,
        ``t`` = moves already made in this episode (0 for the first)."""
        if zeta < 0 or t < 0:
            raise InputError(f"zeta and t must be >= 0, got zeta={zeta}, t={t}")
        return {
            "score_diff": float(phi_next - phi_prev) if self.score_diff else 0.0,
            "exploration": self.exploration_scale * self.exploration_decay**zeta if self.exploration else 0.0,
            "time_penalty": -self.time_penalty_coef * t if self.time_penalty else 0.0,
        }

    def move(self, phi_prev: float, phi_next: float, zeta: int, t: int) -> float:
        return sum(self.move_terms(phi_prev, phi_next, zeta, t).values())

    def capture(self, phi: float, tau: float) -> float:
        """+1 when the captured view beats the local threshold, else -1 (strictly greater wins)."""
        return self.success if phi > tau else self.failure

    def exploration_schedule(self, zetas):
        """The exploration bonus at each zeta (for plots)."""
        import numpy as np

        z = np.asarray(zetas, dtype=np.float64)
        return self.exploration_scale * self.exploration_decay**z if self.exploration else np.zeros_like(z)

    def episode_terms(self, steps, tau: float) -> list[dict[str, float]]:
        """Every step's reward terms under this config, from a recorded episode: ``steps`` is a
        sequence of dicts with ``action``, ``phi_prev``, ``phi`` (the score after the step),
        ``zeta`` and ``t`` (as the env had them before the step). A move gives
        :meth:`move_terms`, CAPTURE ``{"capture": +-1}`` against ``tau``. The same episode under
        another config (``RewardConfig(score_diff=False)``...) shows what each switch removes."""
        from ..constants import CAPTURE_ACTION

        out = []
        for s in steps:
            if int(s["action"]) == CAPTURE_ACTION:
                out.append({"capture": self.capture(float(s["phi"]), float(tau))})
            else:
                out.append(self.move_terms(float(s["phi_prev"]), float(s["phi"]), int(s["zeta"]), int(s["t"])))
        return out
