"""The environment's two injected collaborators, as ``typing.Protocol`` s.

* :class:`Scorer`: the aesthetic model as the environment uses it (the shipped
  :class:`autophoto.aesthetics.model.Scorer` and the tests' fakes implement it).
* :class:`Observer`: turns a pose of an environment into ``(score, features, rgb or None)``.
  :class:`ViewObserver` (the default) renders the one view and scores it with a batch of one;
  the batched vector env passes its batched, cached observer in
  (:class:`autophoto.env.vector.BatchedObserver`), which also answers :meth:`Observer.prefetch`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Scorer(Protocol):
    """What ``AutoPhotoEnv`` needs of an aesthetic model.

    ``score(images) -> (B,) float32``; ``score_and_features(images, layers) -> ((B,), (B, F))``
    float32 in one pass (``layers``: ``"multi"`` or ``"last"``); ``hash``: a string naming the
    weights (view banks and caches are keyed by it); ``model.feature_dim(layers) -> F``.
    """

    model: Any

    def score(self, images) -> np.ndarray: ...

    def score_and_features(self, images, layers: str = "multi") -> tuple[np.ndarray, np.ndarray]: ...

    @property
    def hash(self) -> str: ...


@runtime_checkable
class Observer(Protocol):
    """Observes poses of an environment (it reads the env's public ``renderer``, ``scorer``,
    ``features`` and ``scene``).

    ``observe(env, pose) -> (score, features float32 (F,), rgb (H, W, 3) uint8 or None)``; an
    rgb of None means the view was not rendered (``env.render()`` renders it when asked).
    ``prefetch(env, poses)``: a hint that these poses will be observed next (a batched observer
    scores them in one forward; the default ignores it). Neither changes the env's state.
    """

    def observe(self, env, pose) -> tuple[float, np.ndarray, np.ndarray | None]: ...

    def prefetch(self, env, poses: Sequence) -> None: ...


class ViewObserver:
    """The default observer: render the view, score and featurise it with a batch of one."""

    def observe(self, env, pose):
        rgb = env.renderer.render_rgb(pose)
        s, f = env.scorer.score_and_features([rgb], layers=env.features)
        return float(s[0]), np.asarray(f[0], dtype=np.float32), rgb

    def prefetch(self, env, poses) -> None:
        return None


__all__ = ["Observer", "Scorer", "ViewObserver"]
