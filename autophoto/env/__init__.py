"""The photographer's environment: view banks and thresholds, the paper's reward, and the
Gymnasium environment ``AutoPhoto-v0`` (registered on import)."""

import gymnasium as _gym

from .config import EnvConfig  # noqa: F401 - the environment's configuration

if "AutoPhoto-v0" not in _gym.registry:
    _gym.register(id="AutoPhoto-v0", entry_point="autophoto.env.photo_env:AutoPhotoEnv")
