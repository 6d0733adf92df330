"""Bodies: what a photographer moves (the paper's Sec. 8: a webcam on a Clearpath Jackal).

A :class:`Body` shows the current frame and executes movement actions::

    rgb = body.frame()          # (H, W, 3) uint8 RGB of what the camera sees now
    collided = body.move(a)     # a movement action (never CAPTURE); True: it was refused

A refused (colliding) move leaves the body where it was, as the simulator does and as the
authors ran the robot ("the robot takes no action if the selected action would result in
collision"). :func:`run` drives a :class:`~autophoto.runtime.photographer.Photographer` on a
body until it presses CAPTURE (or the action cap forces it).

Implementations here: :class:`MujocoBody` (a scene, its navigator and a renderer from
:mod:`autophoto.world`) and :class:`EnvBody` (the body of an evaluation-mode
``AutoPhotoEnv``, whose scores, tau and rewards the capture job reports).

What a ROS node implements (not shipped; the robot's side is one class)::

    class JackalBody:
        def __init__(self, node):
            self.bridge = cv_bridge.CvBridge()
            node.create_subscription(Image, "/camera/image_raw", self._on_image, 1)
            self.cmd = node.create_publisher(Twist, "/cmd_vel", 1)
            self.costmap = ...                      # nav2 local costmap, or a bumper topic

        def frame(self):                            # the latest webcam frame, RGB uint8
            return self.bridge.imgmsg_to_cv2(self.latest, desired_encoding="rgb8")

        def move(self, action):                     # 0.25 m steps, 10/30/90 degree turns
            if self.footprint_hits_costmap(action): # "would collide": refuse, do nothing
                return True
            self.drive(ACTION_TRANSLATION_M[action], ACTION_YAW_DEG[action])   # cmd_vel, odometry-closed
            return self.bumper_pressed()            # a bumper hit during the move also counts

The frame goes to ``Photographer.act`` exactly as a rendered one does; the photographer never
sees poses, depth or maps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..constants import CAPTURE_ACTION, MAX_EPISODE_ACTIONS
from ..errors import InputError
from ..world.navigation import Pose, check_action

ON_COLLISION = ("again", "blocked")


@runtime_checkable
class Body(Protocol):
    """A camera that moves: ``frame() -> rgb``, ``move(action) -> collided``."""

    def frame(self) -> np.ndarray: ...

    def move(self, action: int) -> bool: ...


def _movement(action) -> int:
    a = check_action(action)
    if a == CAPTURE_ACTION:
        raise InputError("CAPTURE is not a move: the episode ends with the current frame as the photo "
                         "(run() stops there); move() takes movement actions only")
    return a


class MujocoBody:
    """A body in a MuJoCo scene: ``navigator`` moves it (collisions leave it in place),
    ``renderer`` draws its ``size`` px view. ``pose`` (default: a random navigable one drawn
    with ``rng``) must be navigable. ``trajectory`` lists the poses it has been at."""

    def __init__(self, scene, pose=None, navigator=None, renderer=None, size: int = 128, rng=None):
        from ..world.navigation import Navigator
        from ..world.render import Renderer

        self.scene = scene
        self.nav = navigator if navigator is not None else Navigator(scene)
        self._own_renderer = renderer is None
        self.renderer = renderer if renderer is not None else Renderer(scene, size, size)
        if pose is None:
            pose = self.nav.sample_pose(rng if rng is not None else np.random.default_rng(0))
        pose = pose if isinstance(pose, Pose) else Pose(*pose)
        if not self.nav.is_navigable(pose.x, pose.y):
            raise InputError(f"pose ({pose.x}, {pose.y}, {pose.yaw_deg}) is not navigable in {scene.name}; "
                             "pick one where navigator.is_navigable(x, y) holds")
        self.pose, self.trajectory = pose, [pose]

    def frame(self) -> np.ndarray:
        return self.renderer.render_rgb(self.pose)

    def move(self, action) -> bool:
        self.pose, hit = self.nav.move(self.pose, _movement(action))
        self.trajectory.append(self.pose)
        return bool(hit)

    def close(self) -> None:
        if self._own_renderer:
            self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class EnvBody:
    """The body of an ``AutoPhotoEnv`` in ``mode='eval'`` that has just been reset: ``frame()``
    is the env's current view (the one it scores), ``move(a)`` is ``env.step(a)``. ``steps``
    records, per move, ``{"pose", "score", "action", "reward", "collided"}`` (the start first);
    :meth:`finish` presses CAPTURE (or lets the env force it) and returns the env's final info."""

    def __init__(self, env):
        if getattr(env, "mode", "eval") != "eval":
            raise InputError("EnvBody needs an env in mode='eval' (training truncates instead of capturing)")
        self.env = env
        self.steps = [{"pose": list(env.pose), "score": float(env.phi), "action": None, "reward": 0.0,
                       "collided": False}]

    def frame(self) -> np.ndarray:
        return self.env.render()

    def move(self, action) -> bool:
        a = _movement(action)
        before = self.env.collisions
        _, r, term, trunc, _ = self.env.step(a)
        if term or trunc:
            raise RuntimeError(f"the env ended the episode on a move (at {self.env.t} actions); run() must stop "
                               f"below its cap of {self.env.max_actions} actions")
        hit = self.env.collisions > before
        self.steps.append({"pose": list(self.env.pose), "score": float(self.env.phi), "action": a,
                           "reward": float(r), "collided": bool(hit)})
        return bool(hit)

    def finish(self, action: int = CAPTURE_ACTION) -> dict:
        """End the episode with ``action`` (CAPTURE, or the last chosen action at the cap, which
        the env turns into a forced CAPTURE); the env's final info."""
        _, r, term, trunc, info = self.env.step(int(action))
        if not (term or trunc):
            raise RuntimeError("the episode did not end: finish() takes CAPTURE or the action at the cap")
        forced = bool(info.get("forced_capture"))
        self.steps.append({"pose": list(self.env.pose), "score": float(self.env.phi),
                           "action": int(action) if forced else CAPTURE_ACTION, "reward": float(r),
                           "collided": False, "forced": forced})
        return info


@dataclass
class Episode:
    """What :func:`run` returns: every decision (the last is CAPTURE unless ``forced``), whether
    each move collided (one entry per move, so ``len(actions) - 1`` of them), and the frames
    the photographer saw (when kept; the last is the photo)."""

    actions: list[int] = field(default_factory=list)
    collisions: list[bool] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)
    forced: bool = False
    requeries: int = 0

    @property
    def n_collisions(self) -> int:
        return int(sum(self.collisions))


def run(photographer, body, max_actions: int = MAX_EPISODE_ACTIONS, keep_frames: bool = False,
        on_collision: str = "again", seed: int | None = None) -> Episode:
    """One episode, after ``photographer.reset(seed=seed)`` (a seed makes a sampling
    photographer's episode repeatable): ``photographer.act(body.frame())`` until it chooses CAPTURE; at the
    ``max_actions``-th decision CAPTURE is forced (``forced``: the chosen action was another).

    ``on_collision``: what a refused move leads to.

    * ``"again"`` (default; the authors' robot and the simulator): the body stayed put; the
      next decision is asked on the unchanged frame through ``act``, so the recurrent memory
      sees the repeat ("it is able to learn that repeated actions with no change in state
      means another action should be selected"). The refused move counts as an action.
    * ``"blocked"``: ``photographer.blocked(a)`` answers for the same frame with another action
      (never one refused there), the memory not stepped again; each refused try counts as an
      action (``requeries``).
    """
    if on_collision not in ON_COLLISION:
        raise InputError(f"on_collision must be one of {', '.join(map(repr, ON_COLLISION))}, got {on_collision!r}")
    if isinstance(max_actions, bool) or not isinstance(max_actions, int) or max_actions < 1:
        raise InputError(f"max_actions must be an integer >= 1, got {max_actions!r}")
    photographer.reset(seed=seed)
    ep = Episode()
    a = None
    for t in range(max_actions):
        if a is None:
            rgb = body.frame()
            if keep_frames:
                ep.frames.append(rgb)
            a = int(photographer.act(rgb))
        ep.actions.append(a)
        if a == CAPTURE_ACTION or t + 1 >= max_actions:
            ep.forced = a != CAPTURE_ACTION
            return ep
        hit = bool(body.move(a))
        ep.collisions.append(hit)
        if hit and on_collision == "blocked":
            a = int(photographer.blocked(a))
            ep.requeries += 1
        else:
            a = None
    raise AssertionError("unreachable")  # the loop returns at t = max_actions - 1


__all__ = ["Body", "MujocoBody", "EnvBody", "Episode", "run", "ON_COLLISION"]
