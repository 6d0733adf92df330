"""``autophoto evaluate`` (Table II), ``breakdown`` (per mood, palette...) and ``compare`` (paired runs)."""

import dataclasses
from pathlib import Path
from typing import ClassVar, Literal

from ..constants import MAX_EPISODE_ACTIONS
from ..env.config import EnvConfig
from ..errors import InputError
from ..paths import BANK_CACHE
from ._base import Command, Int, Many, MaybeFamily, MaybeSeeds, NEnvs, Seed, Split, names, scorer_of, seeds

MAX_START_STATES = 10_000  # protocol.MAX_START_STATES (importing it loads numpy; a test checks they agree)
RECORDING = ("--record-cards", "--record-card", "--into-package", "--record-nonstandard")


@dataclasses.dataclass(frozen=True)
class EvalOptions(Command):
    """What evaluate and study share: the scenes, the seeded starts, the methods' files, the env."""

    split: Many[tuple[Split, ...]] = ()
    """scene split (repeatable; default apartments/test); or --family and --seeds"""
    family: MaybeFamily = None
    seeds: MaybeSeeds = None
    """e.g. 1000-1004"""
    episodes_per_scene: Int(1, MAX_START_STATES) = 100
    seed: Seed = 0
    """seed of the start states"""
    budget_limit: Int(0, MAX_EPISODE_ACTIONS) = 16
    """baselines' budget (paper: 16)"""
    agent: str | None = None
    """PPO agent file (.pt; an SB3 zip is read through its policy.pth only; default: the shipped agent)"""
    imitation: str | None = None
    """imitation policy; unset: the shipped one"""
    deterministic: bool = False
    """learned agents act greedily (off: they sample their actions)"""
    bank_cache: str = BANK_CACHE
    weights: str | None = None
    """aesthetic model every method scores with; unset: the shipped one; a learned agent trained on another is refused"""
    n_envs: NEnvs = 8
    checkpoint: str | None = None
    """resumable partial results (PATH.<rule>.json)"""
    json: str | None = None
    into_package: bool = False
    """let the recording flag write into a card shipped inside the package"""
    record_nonstandard: bool = False
    """record a protocol other than the card's (both test splits, its episodes and seed)"""
    env: EnvConfig = EnvConfig()
    """the environment every method runs in (the protocol's scenes, in mode eval)"""

    OUTPUTS: ClassVar[dict] = {"bank_cache": "dir", "checkpoint": "prefix", "json": "file"}
    NOT_RECORDED: ClassVar[tuple] = RECORDING

    def settings(self) -> dict:
        """The env's settings that differ from EnvConfig's defaults (checked by the protocol)."""
        from ..env.settings import changes

        return changes(self.env)

    def check_env(self) -> None:
        """A bad setting fails now, before any agent is loaded or episode run."""
        from ..evaluation.protocol import protocol_env

        protocol_env(self.bank_cache, env_kwargs=self.settings())

    def scenes(self) -> list:
        from ..evaluation.protocol import scene_keys

        self.check_env()
        if self.family is not None or self.seeds is not None:
            if self.family is None or self.seeds is None:
                raise InputError("give --family and --seeds together (or --split)")
            return [(self.family, s) for s in seeds(self.seeds)]
        return scene_keys(list(self.split or ["apartments/test"]))

    def protocol(self, scenes) -> dict:
        """The protocol a card's record is checked against."""
        from ..evaluation.protocol import protocol_env

        return {"scenes": [list(k) for k in scenes], "episodes_per_scene": self.episodes_per_scene, "seed": self.seed,
                "env_kwargs": protocol_env(self.bank_cache, env_kwargs=self.settings())[1]}

    def card_of(self, method: str) -> Path:
        """The JSON card beside the artifact a learned method is loaded from."""
        from ..evaluation.protocol import artifact_card

        return artifact_card(method, agent=self.agent, imitation=self.imitation)

    def record_targets(self, methods, config) -> dict:
        """``{method: card}`` of the learned ``methods``, each checked (before any work) to accept the protocol."""
        from ..evaluation.protocol import record_targets

        return record_targets(methods, config, agent=self.agent, imitation=self.imitation,
                              into_package=self.into_package, nonstandard=self.record_nonstandard)

    def evaluate(self, methods, scenes, budget: str) -> dict:
        from ..evaluation.protocol import evaluate_named

        return evaluate_named(methods, scenes, self.settings(), budget=budget, agent=self.agent,
                              imitation=self.imitation, deterministic=self.deterministic, bank_cache=self.bank_cache,
                              checkpoint=self.checkpoint, scorer=scorer_of(self.weights),
                              progress=lambda s: print(s, flush=True), episodes_per_scene=self.episodes_per_scene,
                              seed=self.seed, budget_limit=self.budget_limit, n_envs=self.n_envs)


@dataclasses.dataclass(frozen=True)
class Evaluate(EvalOptions):
    """Table II: every method from the same seeded starts"""

    methods: str = "autophoto,random,rule-of-thirds,greedy,keyframe,imitation"
    """comma-separated methods"""
    budget: Literal["moves", "actions", "both"] = "both"
    """baselines' budget rule: 16 effective moves (probes free) or 16 actions in all"""
    figures: str | None = None
    """folder for the Table II bar chart and episode lengths"""
    record_cards: bool = False
    """write each learned method's Table II into the card beside its artifact (the card's standard protocol only, never a shipped card: see --record-nonstandard, --into-package)"""

    OUTPUTS: ClassVar[dict] = {**EvalOptions.OUTPUTS, "figures": "dir"}

    def run(self) -> int:
        from ..evaluation import protocol as P
        from ..evaluation.methods import known_methods

        methods = names(self.methods)
        bad = [m for m in methods if P.canonical_method(m) not in known_methods()]
        if bad:
            raise InputError(f"unknown method(s) {', '.join(bad)}; known methods: {', '.join(known_methods())}")
        methods = [P.canonical_method(m) for m in methods]
        scenes = self.scenes()
        cards = self.record_targets(methods, self.protocol(scenes)) if self.record_cards else {}
        res = self.evaluate(methods, scenes, self.budget)
        if self.json:
            P.save_results(res, self.json)
        print(P.table2_markdown(res))
        print("Where the captures are (distance from the start; success against the scene-wide threshold, mean + "
              "std of the whole home's bank):\n")
        print(P.table2_places_markdown(res))
        if self.figures:
            from ..viz.evaluation import save_table2_figures

            print(f"figures in {save_table2_figures(res, self.figures).resolve()}")
        if self.json:
            print(f"results: {Path(self.json).resolve()}")
        for m, card in cards.items():
            P.record_table2(card, res, m, self.invocation())
            print(f"recorded {m}'s Table II in {card}")
        return 0
