"""The runtime: a raw frame in, an action out (the paper's Sec. 8 deployment on a robot).

* :mod:`.photographer`: the :class:`Photographer` protocol (``reset``, ``act(rgb)``,
  ``blocked(action)``) and its implementations for the PPO agent, the imitation policy and the
  frame-only baselines;
* :mod:`.body`: the :class:`Body` protocol (``frame()``, ``move(action) -> collided``), the
  MuJoCo body, the env's body, what a ROS node implements, and :func:`run`;
* :mod:`.fast`: the folded, frozen aesthetic model for batch-1 CPU decisions.

Layering: world -> aesthetics -> env -> agents -> runtime -> evaluation.
"""

from .body import Body, EnvBody, Episode, MujocoBody, run
from .photographer import (
    Photographer,
    PolicyPhotographer,
    RandomPhotographer,
    ThirdsPhotographer,
    make_photographer,
)

__all__ = ["Body", "EnvBody", "Episode", "MujocoBody", "run", "Photographer", "PolicyPhotographer",
           "RandomPhotographer", "ThirdsPhotographer", "make_photographer"]
