"""``autophoto study``: the simulated preference study, the initial view against the captured photo.

The study with people is ``autophoto study serve | simulate | analyze`` (:mod:`.studyweb`).
"""

import dataclasses
import json
from pathlib import Path
from typing import ClassVar

from ..errors import InputError
from ._base import Int
from .evaluate import MAX_START_STATES, EvalOptions


@dataclasses.dataclass(frozen=True)
class Study(EvalOptions):
    """simulated preference study: initial view vs captured photo.

    The study with people: `autophoto study serve --results T2.json --db study.sqlite` (a local web
    page), `autophoto study simulate --db study.sqlite --participants N` (simulated participants
    through the same HTTP endpoints), `autophoto study analyze --db study.sqlite`.
    """

    episodes_per_scene: Int(1, MAX_START_STATES) = 4
    method: str = "autophoto"
    results: str | None = None
    """an evaluate --json file to take the episodes from"""
    photos: Int(1, 100_000) = 64
    """pairs shown (paper: 64 photos)"""
    participants: Int(1, 100_000) = 46
    record_card: bool = False
    """write the result into the method's artifact card"""

    OUTPUTS: ClassVar[dict] = EvalOptions.OUTPUTS

    def run(self) -> int:
        from ..evaluation import protocol as P
        from ..evaluation.methods import is_learned
        from ..evaluation.results import read_episodes
        from ..evaluation.study import format_study, pairs_from_records, preference_study

        method = P.canonical_method(self.method)
        self.check_env()
        res = read_episodes(self.results, [method]) if self.results else None
        card = None
        if self.record_card:
            if not is_learned(method):
                raise InputError(f"--record-card records into a learned method's card; {method!r} has none")
            config = res["config"] if res is not None else self.protocol(self.scenes())
            card = self.record_targets([method], config)[method]
        if res is None:
            res = self.evaluate([method], self.scenes(), "moves")
        pairs = pairs_from_records(res["episodes"][method], n=self.photos, seed=self.seed)
        out = preference_study(pairs, n_participants=self.participants, seed=self.seed)
        out["method"], out["scenes"] = method, res["config"]["scenes"]
        print(format_study(out))
        if self.json:
            from ..runs import write_text

            write_text(Path(self.json), json.dumps(out, indent=1, default=str))
            print(f"results: {Path(self.json).resolve()}")
        if card is not None:
            from ..cards import record_metrics

            keep = ("mean", "se", "n_judgements", "n_kept", "t", "p")
            record_metrics(card, {"preference_study": {**{k: out.get(k) for k in keep}, "command": self.invocation()}})
            print(f"recorded the study in {card}")
        return 0
