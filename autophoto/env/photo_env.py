"""``AutoPhotoEnv``: the photographer's Gymnasium environment (paper Sec. 4, 6.2).

Observation: the aesthetic model's features of the current view (multi-layer by default,
last-layer for the ablation), float32. Actions: ``Discrete(9)`` with the authors' indices
(or 5 for the "w/o 10/90 rotation" ablation). An episode starts at a random navigable pose
(training re-draws starts scoring below scene mean - std, up to 10 tries) and ends with
CAPTURE (+1 / -1 against the local threshold tau of the start position). At the 100th
action training truncates with -1 and evaluation forces a CAPTURE. Collisions leave the
agent in place. Each environment switches scene every 250 episodes.

The Gymnasium contract is enforced: ``step`` before the first ``reset`` or after the
episode ended (termination or truncation) raises :class:`ResetNeeded`; ``step``, ``peek``
and ``reset`` after ``close()`` raise :class:`EnvClosedError` (``close`` itself may be called
any number of times); ``reset(options=...)`` takes a start scene and pose (see :meth:`reset`).

The public contract: ``AutoPhotoEnv(config, observer)`` with an
:class:`~autophoto.env.config.EnvConfig` (every knob, the paper's defaults; the old keyword
arguments still build one) and an :class:`~autophoto.env.observe.Observer` (pose -> score,
features, view; the batched vector env injects its batched, cached one); ``obs`` (the current
observation), ``closed``, :meth:`set_start_states`, :meth:`load_scene`; a step is
:meth:`capture_due` -> :meth:`finish_capture`, or :meth:`apply_move` -> observe ->
:meth:`finish_move`, the one path :meth:`step` and the vector env both take.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import gymnasium as gym
import numpy as np

from ..constants import (
    CAPTURE_ACTION,
    RESAMPLE_TRIES,
)
from ..errors import EnvClosedError, InputError, ResetNeeded  # noqa: F401 - re-exported
from ..paths import shipped
from ..world.navigation import Pose, check_action
from .config import EnvConfig
from .config import build as build_config
from .observe import Observer, ViewObserver
from .rewards import RewardConfig  # noqa: F401 - re-exported (importable from here before EnvConfig)
from .threshold import build_bank, threshold


def default_scorer():
    """The shipped aesthetic model as a Scorer: the one the shipped agent was trained on
    (:data:`autophoto.paths.SHIPPED_AESTHETIC`)."""
    from ..aesthetics.model import Scorer, load_weights

    return Scorer(load_weights(shipped("aesthetic")))


def scorer_for(method):
    """The aesthetic model ``method`` (an agent with a ``scorer_hash``) is scored with when no
    model is given: the shipped one (the caller's scorer check then says what differs, if its
    features are another model's)."""
    return default_scorer()


RESET_OPTIONS = {
    "scene": "(family, seed): one of this env's scenes",
    "pose": "a Pose, (x, y, yaw_deg) or {'x', 'y', 'yaw_deg'}: a navigable start pose",
}


class Counter:
    """A mutable step counter that several environments can share (zeta)."""

    def __init__(self, value: int = 0):
        self.value = int(value)


class AutoPhotoEnv(gym.Env):
    """The AutoPhoto Gymnasium environment (``AutoPhoto-v0``): a camera in a home observes the aesthetic
    model's features of its view, moves (Sec. 4: forward/back 0.25 m, turns of 10/30/90 degrees) or
    captures, and is rewarded by :class:`~autophoto.env.rewards.RewardConfig` against the local threshold of
    its start."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, config: EnvConfig | str | None = None, observer: Observer | None = None, *, scorer=None,
                 zeta: Counter | None = None, start_states: Sequence | None = None, **legacy_kwargs):
        """``config``: an :class:`~autophoto.env.config.EnvConfig` (default: the paper's); the
        keyword arguments of earlier versions (``split=``, ``scenes=``, ``mode=``, ... any
        EnvConfig field) still work and override ``config``'s fields (a string ``config`` is
        the split, as the first positional argument was). ``observer``: an
        :class:`~autophoto.env.observe.Observer` (default: :class:`ViewObserver`, one view at a
        time); ``scorer``: a :class:`~autophoto.env.observe.Scorer` (default: the shipped
        weights, :func:`default_scorer`); ``zeta``: a :class:`Counter` shared by several envs; ``start_states``: see
        :meth:`set_start_states`."""
        from ..world.scenes import make_scene

        if isinstance(config, str):
            config, legacy_kwargs = None, {"split": config, **legacy_kwargs}
        self.config = cfg = build_config(config, **legacy_kwargs)
        self.scene_keys = cfg.scene_keys()
        self._make_scene = make_scene
        self.mode, self.features, self.size = cfg.mode, cfg.features, int(cfg.size)
        self.scorer = scorer if scorer is not None else default_scorer()
        self.observer = observer if observer is not None else ViewObserver()
        self.reward_cfg = cfg.reward
        self.bank_size, self.bank_cache, self.progress = int(cfg.bank_size), cfg.bank_cache, cfg.progress
        self.tau_rule, self.tau_k = cfg.tau_rule, min(int(cfg.tau_k), int(cfg.bank_size))
        self.tau_radius = float(cfg.tau_radius)
        self.start_states = list(start_states) if start_states is not None else None
        self.scene_switch, self.max_actions = int(cfg.scene_switch), int(cfg.max_actions)
        self.zeta = zeta if zeta is not None else Counter()
        self.render_mode = cfg.render_mode
        self.action_space = gym.spaces.Discrete(cfg.n_actions)
        dim = int(self.scorer.model.feature_dim(cfg.features))
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        self._episodes = 0
        self._scene_idx = -1
        self._start_idx = 0
        self._loaded = {}
        self.scene = self.nav = self.renderer = self.bank = None
        self.rgb = self._obs = self.pose = None
        self._pick_scene = True
        self._needs_reset = "call reset() before step()"  # why step() is refused; None during an episode
        self._closed = False

    @property
    def obs(self) -> np.ndarray | None:
        """The current observation (a float32 copy; None before the first reset)."""
        return None if self._obs is None else self._obs.copy()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called."""
        return self._closed

    def set_start_states(self, states: Sequence | None) -> None:
        """The start states of the following plain resets, used in order and cycled (each a
        ``{"scene", "pose"}`` dict of :func:`autophoto.evaluation.protocol.start_states` or a
        ``((family, seed), pose)`` pair); None: random starts again. Restarts at the first."""
        self.start_states = list(states) if states is not None else None
        self._start_idx = 0

    def load_scene(self, scene) -> None:
        """Load one of this env's scenes now (an index into ``scene_keys`` or ``(family, seed)``),
        e.g. to sample start poses from ``env.nav`` before a reset."""
        self._load_scene(scene if isinstance(scene, (int, np.integer)) else self._scene_index(scene))

    # -- scenes ------------------------------------------------------------------------------
    def _load_scene(self, idx: int) -> None:
        from ..world.navigation import Navigator
        from ..world.render import Renderer

        if idx == self._scene_idx:
            return
        if self.renderer is not None:
            self.renderer.close()
        family, seed = self.scene_keys[idx]
        self.scene = self._make_scene(family, seed)
        self.nav = Navigator(self.scene)
        self.renderer = Renderer(self.scene, self.size, self.size)
        self.bank = build_bank(self.scene, self.scorer.score, self.scorer.hash, n=self.bank_size,
                               cache_dir=self.bank_cache, progress=self.progress, navigator=self.nav, size=self.size)
        self._scene_idx = idx

    def _observe(self, pose: Pose):
        return self.observer.observe(self, pose)

    # -- gym API ------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; returns ``(observation, info)``.

        ``seed``: an explicitly seeded reset starts a new run (the same seed gives the same
        episode: scene, start, rewards); zeta, the exploration counter, restarts at 0.

        ``options`` (a dict; ``None`` or ``{}`` is a plain reset) with the keys

        * ``"scene"``: ``(family, seed)``, one of this env's scenes: start there (at a random
          start as usual unless ``"pose"`` is given);
        * ``"pose"``: a :class:`~autophoto.world.navigation.Pose`, ``(x, y, yaw_deg)`` or
          ``{"x", "y", "yaw_deg"}``: start exactly there (no re-sampling of low starts) in the
          ``"scene"`` given, else in the scene a plain reset would use. A pose that is not
          navigable (inside an obstacle, too close to one, or outside the walls) is refused.

        A start state of :func:`autophoto.evaluation.protocol.start_states` (``{"scene", "pose"}``)
        is a valid ``options``. A reset with options overrides ``start_states`` for this episode
        and does not consume one. Unknown keys raise ``ValueError``.
        """
        self._check_open()
        start = self._parse_options(options)
        super().reset(seed=seed)
        self._needs_reset = "the last reset() failed: call reset() again before step()"
        if seed is not None:
            self.zeta.value, self._episodes, self._start_idx = 0, 0, 0
            self._pick_scene = True
        if start:
            pose, phi, obs, rgb = self._start_from_options(start)
        elif self.start_states is not None:
            st = self.start_states[self._start_idx % len(self.start_states)]
            self._start_idx += 1
            fam_seed, pose = (st["scene"], st["pose"]) if isinstance(st, dict) else st
            idx = self.scene_keys.index(tuple(fam_seed))
            self._load_scene(idx)
            pose = pose if isinstance(pose, Pose) else Pose(*pose)
            phi, obs, rgb = self._observe(pose)
        else:
            self._choose_scene()
            pose, phi, obs, rgb = self._sample_start()
        self._episodes += 1
        self.tau = threshold(self.bank, pose, self.tau_rule, self.tau_k, self.tau_radius, fallback="knn")
        self.pose, self.phi, self.rgb, self._obs = pose, phi, rgb, obs
        self.t, self.collisions = 0, 0
        self.start = {"pose": pose, "score": phi}
        self.trajectory = [pose]
        self._pick_scene = False
        self._needs_reset = None
        return obs, self._info(done=False)

    def _choose_scene(self) -> None:
        """The scene of a reset without start states: a random pick on the first (or a seeded)
        reset, then the same scene, switching to the next every ``scene_switch`` episodes."""
        if self._scene_idx < 0 or self._pick_scene:
            self._load_scene(int(self.np_random.integers(0, len(self.scene_keys))))
        elif self._episodes > 0 and self._episodes % self.scene_switch == 0:
            self._load_scene((self._scene_idx + 1) % len(self.scene_keys))
        self._pick_scene = False

    def _sample_start(self):
        """``(pose, phi, obs, rgb)`` of a random start in the loaded scene; training re-draws
        starts scoring below scene mean - std (up to ``RESAMPLE_TRIES``)."""
        low = self.bank.scene_mean - self.bank.scene_std
        for _ in range(RESAMPLE_TRIES if self.mode == "train" else 1):
            pose = self.nav.sample_pose(self.np_random)
            phi, obs, rgb = self._observe(pose)
            if self.mode != "train" or phi >= low:
                break
        return pose, phi, obs, rgb

    def _parse_options(self, options) -> dict:
        """``{"scene": index, "pose": Pose}`` (either may be missing) of reset ``options``."""
        if options is None:
            return {}
        if not isinstance(options, Mapping):
            raise InputError(f"reset options must be a dict or None, got {type(options).__name__}")
        accepted = "; ".join(f"{k!r}: {v}" for k, v in RESET_OPTIONS.items())
        unknown = sorted(map(repr, set(options) - set(RESET_OPTIONS)))
        if unknown:
            raise InputError(f"unknown reset option(s) {', '.join(unknown)}; accepted keys are {accepted}")
        out = {}
        if "scene" in options:
            out["scene"] = self._scene_index(options["scene"])
        if "pose" in options:
            out["pose"] = _as_pose(options["pose"])
        return out

    def _scene_index(self, key) -> int:
        try:
            family, seed = key
            want = (str(family), int(seed))
        except (TypeError, ValueError):
            raise InputError(f"reset option 'scene' must be (family, seed), got {key!r}") from None
        for i, (f, s) in enumerate(self.scene_keys):
            if (str(f), int(s)) == want:
                return i
        names = ", ".join(f"{f}/{s}" for f, s in self.scene_keys[:10])
        more = f" (and {len(self.scene_keys) - 10} more)" if len(self.scene_keys) > 10 else ""
        raise InputError(f"reset option 'scene' {want[0]}/{want[1]} is not one of this env's scenes: {names}{more}")

    def _start_from_options(self, start: dict):
        """``(pose, phi, obs, rgb)`` of a reset with options (already parsed)."""
        if "scene" in start:
            self._load_scene(start["scene"])
            self._pick_scene = False
        else:
            self._choose_scene()
        if "pose" not in start:
            return self._sample_start()
        pose = start["pose"]
        if not self.nav.is_navigable(pose.x, pose.y):
            raise InputError(f"start pose ({pose.x}, {pose.y}, {pose.yaw_deg}) is not navigable in {self.scene.name} "
                             "(inside or too close to an obstacle, or outside the walls); pick a pose where "
                             "env.nav.is_navigable(x, y) holds, e.g. env.nav.sample_pose(rng)")
        return (pose, *self._observe(pose))

    def _check_open(self) -> None:
        if self._closed:
            raise EnvClosedError("this AutoPhotoEnv was closed (close() released its renderer); make a new "
                                 "environment to go on")

    def step(self, action):
        self._check_open()
        a = check_action(action)
        if not self.action_space.contains(a):
            raise InputError(f"action {a} is outside this environment's {self.action_space.n} actions")
        if self._needs_reset:
            raise ResetNeeded(self._needs_reset)
        if self.capture_due(a):
            return self.finish_capture(a)
        new = self.apply_move(a)
        return self.finish_move(new, *self._observe(new))

    # -- the two halves of a step (shared with the batched vector env) ------------------------
    def capture_due(self, action: int) -> bool:
        """Whether ``action`` (already checked) ends the episode with a CAPTURE: CAPTURE itself,
        or any action at the action cap in evaluation mode (a forced CAPTURE)."""
        return action == CAPTURE_ACTION or (self.mode == "eval" and self.t + 1 >= self.max_actions)

    def finish_capture(self, action: int):
        """The step tuple of a CAPTURE (see :meth:`capture_due`): +1 / -1 judged on the current
        view's score against tau; the episode ends."""
        at_cap = self.mode == "eval" and self.t + 1 >= self.max_actions
        self.t += 1
        self._needs_reset = ("the episode ended with CAPTURE" + (" (forced at the action limit)" if at_cap else "")
                             + ": call reset() before step()")
        r = self.reward_cfg.capture(self.phi, self.tau)
        return self._obs.copy(), r, True, False, self._info(done=True, forced=at_cap and action != CAPTURE_ACTION)

    def apply_move(self, action: int) -> Pose:
        """The pose a move ``action`` leads to (a collision keeps the pose and is counted); its
        view is observed next and passed to :meth:`finish_move`."""
        new, hit = self.nav.move(self.pose, action)
        self.collisions += int(hit)
        return new

    def finish_move(self, new: Pose, phi: float, obs, rgb):
        """Reward, counters and truncation of a move to ``new`` whose view is already scored
        (shared with the batched vector env, which scores all views in one pass)."""
        r = self.reward_cfg.move(self.phi, phi, self.zeta.value, self.t)
        self.zeta.value += 1
        self.t += 1
        self.pose, self.phi, self.rgb = new, phi, rgb
        self.trajectory.append(new)
        self._obs = obs
        truncated = self.mode == "train" and self.t >= self.max_actions
        if truncated:
            r = self.reward_cfg.truncation
            self._needs_reset = f"the episode was truncated at {self.max_actions} actions: call reset() before step()"
        return obs, r, False, truncated, self._info(done=truncated)

    def _info(self, done: bool, forced: bool = False) -> dict:
        info = {"scene": self.scene.name, "start_pose": self.start["pose"], "start_score": self.start["score"],
                "pose": self.pose, "score": self.phi, "tau": self.tau, "steps": self.t, "collisions": self.collisions,
                "trajectory": list(self.trajectory)}
        if done:
            scene_tau = self.bank.scene_tau
            info.update(final_pose=self.pose, final_score=self.phi, success=bool(self.phi > self.tau),
                        better_than_init=bool(self.phi > self.start["score"]), forced_capture=forced,
                        scene_tau=scene_tau, success_scene=bool(self.phi > scene_tau))
        return info

    def peek(self, action) -> tuple[Pose, float, bool]:
        """``(pose, score, collided)`` of what ``action`` would lead to, WITHOUT taking it (no
        state change, no reward, not counted). Baselines use it for probes (Greedy's try and
        undo); budgets count probes themselves. CAPTURE peeks at the current view."""
        self._check_open()
        a = check_action(action)
        if not self.action_space.contains(a):
            raise InputError(f"action {a} is outside this environment's {self.action_space.n} actions")
        if self.scene is None:
            raise ResetNeeded("call reset() before peek()")
        new, hit = self.nav.move(self.pose, a)
        if new == self.pose:
            return new, self.phi, hit
        phi, _, _ = self._observe(new)
        return new, phi, hit

    def prefetch(self, actions) -> None:
        """Hand the views ``actions`` would lead to to the observer's ``prefetch`` (the batched
        vector env's observer scores them in one forward and its cache answers the following
        :meth:`peek` calls; the default observer ignores them). Changes no state."""
        self._check_open()
        if self.scene is None:
            return
        poses = []
        for a in actions:
            new, _ = self.nav.move(self.pose, check_action(a))
            if new != self.pose and new not in poses:
                poses.append(new)
        if poses:
            self.observer.prefetch(self, poses)

    def render(self):
        """The current RGB view (rendered now when a cached observation skipped the render)."""
        if self.rgb is None and self.pose is not None and self.renderer is not None:
            self.rgb = self.renderer.render_rgb(self.pose)
        return None if self.rgb is None else self.rgb.copy()

    def close(self):
        """Release the renderer; idempotent. A closed env refuses ``step``, ``peek`` and ``reset``."""
        self._closed = True
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


def _as_pose(p) -> Pose:
    """A Pose from a Pose, ``(x, y, yaw_deg)`` or ``{"x", "y", "yaw_deg"}`` (reset option 'pose')."""
    if isinstance(p, Pose):
        return p
    try:
        if isinstance(p, Mapping):
            return Pose.from_dict(p)
        if len(p) != 3:
            raise InputError(f"{len(p)} numbers")
        return Pose(*p)
    except (TypeError, KeyError, ValueError) as e:
        raise InputError(f"reset option 'pose' must be a Pose, (x, y, yaw_deg) or {{'x', 'y', 'yaw_deg'}} of finite "
                         f"numbers, got {p!r} ({e})") from None


