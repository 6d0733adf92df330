"""Generalised advantage estimation written out, and checked against SB3's own computation.

PPO (Schulman et al. 2017) weighs each action's log-probability by an advantage estimate. SB3's
rollout buffer computes it with GAE (Schulman et al. 2016, arXiv:1506.02438) from the rollout's
rewards ``r_t``, the critic's values ``V(s_t)`` and where episodes start:

    delta_t = r_t + gamma * V(s_{t+1}) * (1 - done_{t+1}) - V(s_t)      (the TD error)
    A_t     = delta_t + gamma * lambda * (1 - done_{t+1}) * A_{t+1}     (A_T = delta_T)
    R_t     = A_t + V(s_t)                                              (the lambda-return)

where ``done_{t+1}`` says that step t ended its episode (so nothing is bootstrapped across it).
:func:`td_errors` and :func:`gae` compute them with plain numpy, one line of the formula each;
:func:`sb3_gae` hands the same numbers to SB3's ``RolloutBuffer.compute_returns_and_advantage``,
so that a reader (notebook 04) can see the two agree. :func:`clipped_surrogate` is PPO's clipped
objective per sample, as a function of the probability ratio, and :func:`update_diagnostics`
sums up what SB3 logged of a run's updates (KL, clip fraction, entropy).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def _as_1d(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite numbers")
    return a


def _episode_ends(n: int, episode_starts, last_done: bool) -> np.ndarray:
    """``done_{t+1}`` for t = 0..n-1: step t ended an episode (the next step starts one, or the
    rollout's last step was terminal)."""
    starts = np.asarray(episode_starts, dtype=bool).reshape(-1) if episode_starts is not None else np.zeros(n, bool)
    if starts.shape != (n,):
        raise InputError(f"episode_starts must have one entry per step ({n}), got {starts.shape[0]}")
    return np.append(starts[1:], bool(last_done)).astype(np.float64)


def td_errors(rewards, values, last_value: float = 0.0, episode_starts=None, last_done: bool = True,
              gamma: float = 0.99) -> np.ndarray:
    """``delta_t = r_t + gamma V(s_{t+1}) (1 - done_{t+1}) - V(s_t)`` for a rollout of one env:
    ``rewards`` and ``values`` per step, ``last_value`` the value of the state after the last step
    (ignored when ``last_done``), ``episode_starts`` (default: one episode) whether each step
    starts an episode."""
    r, v = _as_1d(rewards, "rewards"), _as_1d(values, "values")
    if r.shape != v.shape:
        raise InputError(f"rewards and values need one entry per step each, got {r.size} and {v.size}")
    ends = _episode_ends(r.size, episode_starts, last_done)
    nxt = np.append(v[1:], float(last_value))
    return r + gamma * nxt * (1.0 - ends) - v


def gae(rewards, values, last_value: float = 0.0, episode_starts=None, last_done: bool = True,
        gamma: float = 0.99, lam: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """``(advantages, returns)`` by GAE(``gamma``, ``lam``) from the TD errors
    (:func:`td_errors`), summed backwards: ``A_t = delta_t + gamma lam (1 - done_{t+1}) A_{t+1}``;
    the returns are ``A_t + V(s_t)``."""
    delta = td_errors(rewards, values, last_value, episode_starts, last_done, gamma)
    ends = _episode_ends(delta.size, episode_starts, last_done)
    adv = np.zeros_like(delta)
    running = 0.0
    for t in reversed(range(delta.size)):
        running = delta[t] + gamma * lam * (1.0 - ends[t]) * running
        adv[t] = running
    return adv, adv + _as_1d(values, "values")


def sb3_gae(rewards, values, last_value: float = 0.0, episode_starts=None, last_done: bool = True,
            gamma: float = 0.99, lam: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """``(advantages, returns)`` as SB3 computes them: the same rollout put into a
    ``stable_baselines3`` ``RolloutBuffer`` (one env), then its ``compute_returns_and_advantage``
    (what PPO and sb3-contrib's RecurrentPPO run after every rollout)."""
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.buffers import RolloutBuffer

    r, v = _as_1d(rewards, "rewards"), _as_1d(values, "values")
    n = r.size
    starts = np.zeros(n, bool) if episode_starts is None else np.asarray(episode_starts, bool).reshape(-1)
    buf = RolloutBuffer(n, spaces.Box(-1.0, 1.0, (1,), np.float32), spaces.Discrete(2), device="cpu",
                        gae_lambda=lam, gamma=gamma, n_envs=1)
    for t in range(n):
        buf.add(np.zeros((1, 1), np.float32), np.zeros((1, 1)), np.array([r[t]]), np.array([starts[t]]),
                torch.tensor([v[t]]), torch.zeros(1))
    buf.compute_returns_and_advantage(torch.tensor([float(last_value)]), np.array([bool(last_done)]))
    return buf.advantages.reshape(-1).astype(np.float64), buf.returns.reshape(-1).astype(np.float64)


def clipped_surrogate(ratio, advantage: float, clip_range: float = 0.2) -> np.ndarray:
    """PPO's clipped objective of one sample, ``min(rho A, clip(rho, 1 - eps, 1 + eps) A)``, for
    each probability ratio ``rho = pi(a|s) / pi_old(a|s)`` in ``ratio``: flat once the ratio has
    moved past ``1 + eps`` (A > 0) or below ``1 - eps`` (A < 0), so a step gains nothing by moving
    the policy further than that."""
    rho = np.asarray(ratio, dtype=np.float64)
    return np.minimum(rho * advantage, np.clip(rho, 1.0 - clip_range, 1.0 + clip_range) * advantage)


DIAGNOSTICS = (("approx_kl", "approx_kl"), ("clip_fraction", "clip_fraction"), ("entropy", "entropy_loss"),
               ("policy_loss", "policy_loss"), ("value_loss", "value_loss"))


def update_diagnostics(rows) -> dict:
    """The mean over a run's logged PPO iterations (:func:`autophoto.agents.ppo.read_progress`'s
    rows) of what SB3 measured after each update: ``approx_kl`` (how far the update moved the
    policy), ``clip_fraction`` (the share of samples whose ratio left ``[1 - eps, 1 + eps]``),
    ``entropy`` (the policy's mean entropy in nats: minus SB3's ``entropy_loss``),
    ``policy_loss`` and ``value_loss``; with ``iterations``, the number of iterations that
    logged them. A key no iteration logged is left out."""
    rows = list(rows)
    out = {"iterations": 0}
    for name, key in DIAGNOSTICS:
        vals = [float(r[key]) for r in rows if key in r and np.isfinite(float(r[key]))]
        if vals:
            out[name] = float(np.mean(vals)) * (-1.0 if key == "entropy_loss" else 1.0)
            out["iterations"] = max(out["iterations"], len(vals))
    return out


__all__ = ["td_errors", "gae", "sb3_gae", "clipped_surrogate", "update_diagnostics"]
