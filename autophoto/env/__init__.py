"""The photographer's environment: view banks and thresholds, the paper's reward, and the
Gymnasium environment ``AutoPhoto-v0`` (registered on import).

``from autophoto.env import AutoPhotoEnv, EnvConfig`` (the classes load on first use).
"""

import gymnasium as _gym

from .._lazy import exports
from .config import EnvConfig  # noqa: F401 - the environment's configuration, exported in __all__

if "AutoPhoto-v0" not in _gym.registry:
    _gym.register(id="AutoPhoto-v0", entry_point="autophoto.env.photo_env:AutoPhotoEnv")

__getattr__, __dir__, __all__ = exports(__name__, globals(), {
    "AutoPhotoEnv": ".photo_env", "default_scorer": ".photo_env",
    "BatchedAutoPhotoVecEnv": ".vector",
    "WorkerVecEnv": ".workers", "Placement": ".workers",
    "RewardConfig": ".rewards",
    "Observer": ".observe", "ViewObserver": ".observe",
    "ViewBank": ".threshold", "build_bank": ".threshold",
    "score_levels": ".levels",
}, eager=("EnvConfig",))
