"""``autophoto capture`` (``autophoto demo``): the main job, the agent photographs a scene."""

import dataclasses
from pathlib import Path
from typing import ClassVar, Literal

from ..constants import DEMO_FAMILY, DEMO_SEED, DEMO_START
from ..env.config import EnvConfig
from ..paths import BANK_CACHE
from ._base import Command, Family, ImageSide, Int, Pose, Seed
from .evaluate import MAX_START_STATES


@dataclasses.dataclass(frozen=True)
class Capture(Command):
    """the main job: the agent photographs a scene; pictures and a replay"""

    family: Family = DEMO_FAMILY
    seed: Seed = DEMO_SEED
    out: str = "out/capture"
    start: Int(0, MAX_START_STATES - 1) = DEMO_START
    """index into the scene's seeded start states (the default scene and start: the demo's, the shipped agent's usual episode in an unseen loft)"""
    start_seed: Seed = 0
    """seed of the start states (as in evaluate)"""
    pose: Pose = None
    """explicit start pose instead of --start"""
    method: Literal["autophoto", "imitation"] = "autophoto"
    agent: str | None = None
    """PPO agent file; unset: the shipped agent"""
    imitation: str | None = None
    """imitation policy; unset: the shipped one"""
    deterministic: bool = False
    """the agent acts greedily (off: it samples its actions)"""
    bank_cache: str = BANK_CACHE
    photo_size: ImageSide = 512
    no_html: bool = False
    """no meshcat replay"""
    no_video: bool = False
    """no episode video (episode.mp4 or episode.gif)"""
    env: EnvConfig = EnvConfig()
    """the environment of the capture (the scene's, in mode eval)"""

    OUTPUTS: ClassVar[dict] = {"out": "dir", "bank_cache": "dir"}

    def run(self) -> int:
        from ..agents.ppo import load_agent
        from ..env.settings import changes
        from ..evaluation.capture import check_start_pose, env_config
        from ..evaluation.methods import make_method
        from ..viz.capture import capture

        settings = changes(self.env)
        env_config(self.family, self.seed, bank_cache=self.bank_cache, env_kwargs=settings)  # a bad setting: now
        if self.pose is not None:  # a pose outside the scene: now, before the agent is loaded
            check_start_pose(self.family, self.seed, self.pose)
        if self.method == "autophoto":
            agent = load_agent(self.agent, deterministic=self.deterministic)
        else:
            agent = make_method(self.method, agent=self.agent, imitation=self.imitation,
                                deterministic=self.deterministic)
        res = capture(self.family, self.seed, self.out, agent=agent, start=self.start, start_seed=self.start_seed,
                      pose=self.pose, bank_cache=self.bank_cache, photo_size=self.photo_size, html=not self.no_html,
                      video=not self.no_video, env_kwargs=settings)
        verdict = "beats" if res["success"] else "does not beat"
        print(f"{res['scene']}: {res['agent']} took {res['steps']} actions; score {res['initial_score']:.3f} -> "
              f"{res['final_score']:.3f}, which {verdict} the local threshold tau = {res['tau']:.3f}")
        for label, p in res["files"].items():
            print(f"{label:10s} {Path(p).resolve()}")
        return 0
