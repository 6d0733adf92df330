"""A command line recorded by an earlier version (in a card, a results file, a page) in today's
spelling: the options it used that were renamed when the options came to be generated from the
configs. What a card records stays as it was run; this is how it is shown and rerun today."""

import re
import shlex

#: (command words, old option) -> today's option; an option that took no value maps to one with it
RENAMED = {("train", "--steps"): "--total-steps", ("train", "--features"): "--env.features",
           ("train", "--n-actions"): "--env.n-actions", ("train", "--no-score-diff"): "--env.reward.no-score-diff",
           ("train", "--no-exploration"): "--env.reward.no-exploration",
           ("imitation", "--demos"): "--n-demos",
           ("ablate", "--preset"): "--agent.preset", ("ablate", "--steps"): "--agent.total-steps",
           ("ablate", "--seed"): "--agent.seed", ("ablate", "--split"): "--splits",
           ("ablate", "--no-spread"): "--spread-seed None"}
#: the old way to give an environment setting, ``--set KEY=VALUE``
_SET = re.compile(r"^(?P<key>[a-z_.]+)=(?P<value>.*)$")


def _setting(words: tuple, text: str) -> list[str]:
    """``--set KEY=VALUE`` as today's ``--env.KEY VALUE`` (a switch: ``--env.KEY`` or ``--env.no-KEY``,
    nothing when VALUE is its default)."""
    from ..env.config import EnvConfig

    m = _SET.match(text)
    if not m:
        return ["--set", text]
    key, value = m["key"], m["value"]
    *head, last = key.split(".")
    default = EnvConfig()
    for h in head:
        default = getattr(default, h, None)
    default = getattr(default, last, None)
    prefix = ("--agent.env." if words[0] == "ablate" else "--env.") + "".join(f"{h}." for h in head)
    flag = last.replace("_", "-")
    if isinstance(default, bool):
        on = value.lower() in ("1", "true", "yes", "on")
        return [] if on == default else [prefix + (flag if on else "no-" + flag)]
    return [prefix + flag, value]


def current_spelling(command: str) -> str:
    """``command`` (``autophoto ...`` lines joined by ``;`` or ``&&``) with every renamed option in
    today's spelling; a line of today's spelling is returned as it is."""
    out = []
    for part in re.split(r"(\s*(?:;|&&)\s*)", command):
        argv = shlex.split(part) if part.strip() not in (";", "&&", "") else None
        if not argv or argv[0] != "autophoto":
            out.append(part)
            continue
        words = tuple(argv[1:3])
        new, i = ["autophoto"], 1
        while i < len(argv):
            a = argv[i]
            key = next((k for k in RENAMED if k[0] == words[0] and k[1] == a), None)
            if a == "--set" and i + 1 < len(argv):
                new += _setting(words, argv[i + 1])
                i += 2
                continue
            if a == "--ray" and (i + 1 == len(argv) or argv[i + 1].startswith("-")):
                new += ["--ray", "local"]
            elif key is not None:
                new += RENAMED[key].split()
            else:
                new.append(a)
            i += 1
        out.append(shlex.join(new))
    return "".join(out)
