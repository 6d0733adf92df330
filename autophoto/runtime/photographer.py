"""Photographers: a raw RGB frame in, an action out (the paper's Sec. 8 deployment).

A :class:`Photographer` holds everything a decision needs between frames (the LSTM state and
``episode_start`` of a recurrent policy, a baseline's budget)::

    ph.reset(seed=None)          # a new episode (the memory cleared; a seed fixes its sampling)
    a = ph.act(rgb)              # (H, W, 3) uint8 -> an action index (CAPTURE_ACTION ends it)
    a2 = ph.blocked(a)           # the body refused a: another action for the same frame

``blocked`` is the re-query rule of the robot ("if the suggested action would lead to a
collision, then the RL model is queried again until the proposed action is valid"): it answers
for the frame of the last ``act`` with every action refused since then masked out (the next
best, or a re-draw from the renormalised distribution of a sampling policy), and leaves the
memory as ``act`` left it, so the policy has seen this frame once. It never returns a refused
action; with every move refused it returns CAPTURE. (The other reading, asking ``act`` again on
the unchanged frame so that the memory sees the repeat, is what the simulator and
:func:`~autophoto.runtime.body.run`'s default do.)

Implementations: :class:`PolicyPhotographer` for the learned agents (the PPO agent of
:func:`autophoto.agents.ppo.load_agent`, the :class:`~autophoto.agents.imitation.ImitationAgent`,
anything with the batched ``act(obs, state, episode_start)`` API), with ``fast=True`` for the
folded aesthetic model of :mod:`.fast` (frozen TorchScript, or ONNX Runtime with
``backend="onnx"``); :class:`RandomPhotographer` and
:class:`ThirdsPhotographer` for the baselines that decide from the current frame alone.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..agents.baselines import (
    THIRDS_TOLERANCE,
    dominant_blob,
    movement_actions,
    spectral_residual_saliency,
    thirds_decision,
    thirds_satisfied,
)
from ..constants import ACTION_TRANSLATION_M, BASELINE_BUDGET_STEPS, CAPTURE_ACTION, N_ACTIONS
from ..errors import InputError


@runtime_checkable
class Photographer(Protocol):
    """Frame in, action out; see the module docstring."""

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, rgb: np.ndarray) -> int: ...

    def blocked(self, action: int) -> int: ...


def _check_blocked(action, n_actions: int, refused: set) -> int:
    a = int(action)
    if a == CAPTURE_ACTION or not 0 <= a < n_actions:
        raise InputError(f"blocked() takes the movement action the body refused (0..{n_actions - 1} but "
                         f"CAPTURE {CAPTURE_ACTION}), got {action!r}")
    refused.add(a)
    return a


class PolicyPhotographer:
    """A learned policy behind the aesthetic model: ``act(rgb)`` scores and featurises the frame
    (``scorer``, one image, the env's preprocessing) and asks ``agent`` for one decision with the
    LSTM state and ``episode_start`` it holds. ``score`` is the aesthetic score of the last frame.

    ``agent``: a :class:`~autophoto.agents.ppo.PPOAgent` (an SB3 recurrent policy), an
    :class:`~autophoto.agents.imitation.ImitationAgent`, or any object with the batched
    ``act(obs (1, D), state, episode_start (1,)) -> (actions, state)``. ``fast``: the folded
    CNN (:func:`.fast.fast_features`) instead of ``scorer``'s eager model; the same actions on
    the frames tested, scores within :data:`.fast.SCORE_ATOL`. ``backend`` (with ``fast``):
    ``"torchscript"`` (frozen) or ``"onnx"`` (an ONNX Runtime session on
    ``torch.get_num_threads()`` threads as they are at construction; TorchScript with a warning
    when onnxruntime is not installed). ``self.backend`` is the one that runs (None: not fast).
    """

    def __init__(self, agent, scorer=None, features: str = "multi", fast: bool = False, n_actions: int = N_ACTIONS,
                 backend: str = "torchscript"):
        from ..agents.common import check_scorer
        from ..env.photo_env import scorer_for
        from .fast import BACKENDS

        self.agent = agent
        self.scorer = scorer if scorer is not None else scorer_for(agent)  # the shipped model it was trained on
        check_scorer(agent, self.scorer)
        self.features, self.n_actions = features, int(n_actions)
        self.name = getattr(agent, "name", type(agent).__name__)
        if backend not in BACKENDS:
            raise InputError(f"unknown backend {backend!r}; valid values: {', '.join(map(repr, BACKENDS))}")
        if backend != "torchscript" and not fast:
            raise InputError(f"backend={backend!r} is a backend of the fast path: pass fast=True with it")
        self.backend = None
        self._fast = self._build_fast(backend) if fast else None
        self._sb3 = self._sb3_policy()
        self._gen = None
        self.reset()

    def _build_fast(self, backend: str):
        from .fast import fast_features, resolve_backend

        self.backend = resolve_backend(backend)
        return fast_features(self.scorer.model, self.features, self.scorer.preset.input_size,
                             channels_last=self.scorer.channels_last, backend=self.backend)

    def reset(self, seed: int | None = None) -> None:
        import torch

        self.state, self.start = None, np.ones(1, dtype=bool)
        self._last = None  # (obs, state before, episode_start) of the last act()
        self._refused: set[int] = set()
        self.score = None
        if seed is not None:
            if hasattr(self.agent, "reseed"):
                self.agent.reseed(int(seed))
            self._gen = torch.Generator().manual_seed(int(seed))
        elif self._gen is None:
            self._gen = torch.Generator().manual_seed(0)

    def observe(self, rgb) -> tuple[float, np.ndarray]:
        """``(score, features)`` of one frame (what the env computes for its view)."""
        if self._fast is None:
            s, f = self.scorer.score_and_features([rgb], layers=self.features)
            return float(s[0]), np.asarray(f[0], dtype=np.float32)
        import torch

        from ..aesthetics.model import preprocess

        x = preprocess([rgb], self.scorer.preset)  # contiguous NCHW: what the onnx backend takes
        if self.scorer.channels_last and self.backend == "torchscript":
            x = x.contiguous(memory_format=torch.channels_last)
        with torch.inference_mode():
            s, f = self._fast(x)
        return float(s[0]), f[0].numpy().astype(np.float32, copy=False)

    @property
    def sb3_policy(self):
        """The agent's sb3-contrib recurrent policy (shared actor LSTM), or None for an agent
        without one (the imitation policy, an MLP ablation)."""
        return self._sb3

    def _sb3_policy(self):
        """The agent's sb3-contrib recurrent policy (shared actor LSTM), or None."""
        if hasattr(getattr(self.agent, "policy", None), "step"):  # the imitation BCPolicy
            return None
        model = getattr(self.agent, "model", None)
        sb3 = getattr(model, "policy", model)
        ok = getattr(sb3, "lstm_actor", None) is not None and hasattr(sb3, "get_distribution")
        return sb3 if ok else None

    def act(self, rgb) -> int:
        import torch

        self.score, obs = self.observe(rgb)
        self._last = (obs, self.state, self.start)
        self._refused = set()
        if self._fast is not None and self._sb3 is not None:
            from .fast import sample, sb3_step

            with torch.inference_mode():
                logits, self.state = sb3_step(self._sb3, torch.from_numpy(obs[None]), self.state, bool(self.start[0]))
                a = sample(logits, bool(getattr(self.agent, "deterministic", False)))
        else:
            a, self.state = self.agent.act(obs[None], self.state, self.start)
        self.start = np.zeros(1, dtype=bool)
        return int(np.asarray(a).reshape(-1)[0])

    def logits(self, obs, state, episode_start):
        """The policy's action logits (a torch (n_actions,) tensor) for one observation, or None
        for an agent that exposes no distribution (it is then asked again, see :meth:`blocked`)."""
        import torch

        from .fast import sb3_step

        policy = getattr(self.agent, "policy", None)
        with torch.inference_mode():
            if hasattr(policy, "step"):  # the imitation BCPolicy
                return policy.step(torch.as_tensor(obs[None]), state, episode_start)[0][0]
            if self._sb3 is not None:
                if state is not None:
                    state = tuple(torch.as_tensor(np.asarray(s), dtype=torch.float32) for s in state)
                return sb3_step(self._sb3, torch.as_tensor(obs[None]), state, bool(episode_start[0]))[0][0]
        return None

    def blocked(self, action: int) -> int:
        """Another action for the frame of the last :meth:`act` (see the module docstring)."""
        import torch

        if self._last is None:
            raise RuntimeError("blocked() answers for the frame of the last act(); call act(rgb) first")
        _check_blocked(action, self.n_actions, self._refused)
        moves = [m for m in movement_actions(self.n_actions) if m not in self._refused]
        if not moves:
            return CAPTURE_ACTION
        obs, state, start = self._last
        logits = self.logits(obs, state, start)
        if logits is None:  # no distribution: ask again from the same memory, a few times
            for _ in range(8):
                a, _ = self.agent.act(obs[None], state, start)
                a = int(np.asarray(a).reshape(-1)[0])
                if a not in self._refused:
                    return a
            return moves[0]
        masked = logits.clone().float()
        masked[sorted(self._refused)] = -torch.inf
        if getattr(self.agent, "deterministic", False):
            return int(masked.argmax())
        return int(torch.multinomial(torch.softmax(masked, -1), 1, generator=self._gen)[0])


def policy_trace(agent, scorer, frames, features: str = "multi") -> dict:
    """What the AutoPhoto agent thought along an episode: for each frame in order (the views it
    decided on, from an episode's start), the aesthetic score, the policy's action probabilities
    and the critic's value, from the LSTM memory of the frames before. The memory depends only
    on what was seen, so replaying the frames gives the episode's own probabilities. Returns
    ``{"score": (T,), "probs": (T, n_actions), "value": (T,)}`` (numpy). Needs a recurrent PPO
    agent (:func:`autophoto.agents.ppo.load_agent`); raises ValueError for other agents."""
    import torch

    from .fast import sb3_heads

    ph = PolicyPhotographer(agent, scorer, features=features)
    policy = ph.sb3_policy
    if policy is None:
        raise InputError("policy_trace needs a recurrent PPO agent (sb3-contrib RecurrentPPO with its LSTM); "
                         f"{getattr(agent, 'name', type(agent).__name__)!r} exposes no such policy")
    frames = list(frames)
    if not frames:
        raise InputError("no frames to trace")
    scores, probs, values, state = [], [], [], None
    with torch.inference_mode():
        for k, rgb in enumerate(frames):
            score, obs = ph.observe(rgb)
            logits, value, state = sb3_heads(policy, torch.from_numpy(obs[None]), state, k == 0)
            scores.append(score)
            probs.append(torch.softmax(logits[0].float(), -1).numpy())
            values.append(float(value[0]))
    return {"score": np.array(scores), "probs": np.stack(probs), "value": np.array(values)}


class RandomPhotographer:
    """The Random baseline on frames: uniform movement actions, CAPTURE after ``budget`` moves
    (16, the paper's). ``blocked`` re-draws among the moves not refused from this frame."""

    name = "random"

    def __init__(self, budget: int = BASELINE_BUDGET_STEPS, n_actions: int = N_ACTIONS, seed: int = 0):
        self.budget, self.n_actions = int(budget), int(n_actions)
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None or not hasattr(self, "rng"):
            self.rng = np.random.default_rng(0 if seed is None else int(seed))
        self.moves, self._refused, self._acted = 0, set(), False

    def _draw(self) -> int:
        actions = [a for a in movement_actions(self.n_actions) if a not in self._refused]
        if not actions:
            return CAPTURE_ACTION
        self.moves += 1
        return int(self.rng.choice(actions))

    def act(self, rgb) -> int:
        self._refused, self._acted = set(), True
        if self.moves >= self.budget:
            return CAPTURE_ACTION
        return self._draw()

    def blocked(self, action: int) -> int:
        if not self._acted:
            raise RuntimeError("blocked() answers for the frame of the last act(); call act(rgb) first")
        _check_blocked(action, self.n_actions, self._refused)
        return self._draw()


class ThirdsPhotographer:
    """The Rule of Thirds baseline on frames (spectral-residual saliency of the frame itself;
    :func:`~autophoto.agents.baselines.thirds_decision`): CAPTURE when the dominant blob sits on
    a lower third or after ``budget`` moves. A translation after which the frame did not change
    collided (the body stayed put): as the baseline does, it is avoided from that view, and so
    is every action passed to ``blocked``."""

    name = "rule-of-thirds"

    def __init__(self, budget: int = BASELINE_BUDGET_STEPS, n_actions: int = N_ACTIONS,
                 tolerance: float = THIRDS_TOLERANCE, seed: int = 0):
        self.budget, self.n_actions, self.tolerance = int(budget), int(n_actions), float(tolerance)
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None or not hasattr(self, "rng"):
            self.rng = np.random.default_rng(0 if seed is None else int(seed))
        self.explore_left = bool(self.rng.integers(2))
        self.moves, self.avoid, self._prev, self._last_action, self._view = 0, set(), None, None, None

    def act(self, rgb) -> int:
        rgb = np.asarray(rgb)
        stuck = (self._prev is not None and self._last_action is not None
                 and ACTION_TRANSLATION_M[self._last_action] != 0 and np.array_equal(rgb, self._prev))
        if stuck:
            self.avoid.add(self._last_action)
        else:
            self.avoid = set()
        sal = spectral_residual_saliency(rgb)
        h, w = sal.shape
        self._view = (dominant_blob(sal), w, h)
        self._prev = rgb.copy()
        return self._decide()

    def _decide(self) -> int:
        blob, w, h = self._view
        if thirds_satisfied(blob, w, h, self.tolerance) or self.moves >= self.budget:
            a = CAPTURE_ACTION
        else:
            a = thirds_decision(blob, w, h, self.n_actions, self.tolerance, self.explore_left, self.avoid)
            if a in self.avoid:  # the exploring turn itself refused: any move left
                left = [m for m in movement_actions(self.n_actions) if m not in self.avoid]
                a = left[0] if left else CAPTURE_ACTION
        if a != CAPTURE_ACTION:
            self.moves += 1
        self._last_action = a
        return a

    def blocked(self, action: int) -> int:
        if self._view is None:
            raise RuntimeError("blocked() answers for the frame of the last act(); call act(rgb) first")
        _check_blocked(action, self.n_actions, self.avoid)  # the refused try stays charged, as in the baseline
        return self._decide()


BASELINES = {"random": RandomPhotographer, "rule-of-thirds": ThirdsPhotographer}


def make_photographer(method, scorer=None, **kw):
    """A Photographer for ``method``: 'random' or 'rule-of-thirds' (frame-only baselines), or an
    agent object (PPO, imitation, anything with the batched ``act``) wrapped in a
    :class:`PolicyPhotographer`. Baselines that probe or backtrack (Greedy, Key Frame) need
    the simulator's look-ahead, not frames: they are refused."""
    if isinstance(method, str):
        if method not in BASELINES:
            raise InputError(f"no frame-only photographer {method!r}; use one of {', '.join(BASELINES)} or pass an "
                             "agent (greedy and key-frame probe or backtrack in the simulator: they need the env)")
        return BASELINES[method](**kw)
    return PolicyPhotographer(method, scorer=scorer, **kw)


__all__ = ["Photographer", "PolicyPhotographer", "policy_trace", "RandomPhotographer", "ThirdsPhotographer", "BASELINES",
           "make_photographer"]
