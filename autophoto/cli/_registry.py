"""The commands: their words, the dataclass of each (imported only when it runs), the overview
``autophoto --help`` prints, and a command line resolved into its command's object."""

import ast
import importlib
import importlib.util

from ..errors import InputError

#: command words -> "module:Class" in this package (imported when that command runs)
COMMANDS = {
    ("scenes", "gallery"): "scenes:Gallery", ("scenes", "show"): "scenes:Show", ("scenes", "info"): "scenes:Info",
    ("tour",): "scenes:Tour",
    ("bench", "render"): "bench:Render", ("bench", "env"): "bench:Env", ("bench", "decide"): "bench:Decide",
    ("bench", "train"): "bench:Train",
    ("data", "ava-like"): "data:AvaLike", ("data", "cpc-like"): "data:CpcLike",
    ("aesthetics", "train"): "aesthetics:Train", ("aesthetics", "ablate-loss"): "aesthetics:AblateLoss",
    ("aesthetics", "evaluate"): "aesthetics:Evaluate",
    ("bank", "build"): "bank:Build", ("bank", "levels"): "bank:Levels",
    ("train",): "train:Train",
    ("agent", "export"): "train:Export", ("agent", "import"): "train:Import",
    ("imitation", "train"): "imitation:Train",
    ("evaluate",): "evaluate:Evaluate", ("breakdown",): "results:Breakdown", ("compare",): "results:Compare",
    ("study",): "study:Study", ("study", "serve"): "studyweb:Serve", ("study", "simulate"): "studyweb:Simulate",
    ("study", "analyze"): "studyweb:Analyze",
    ("ablate",): "ablate:Ablate",
    ("reproduce",): "reproduce:Reproduce",
    ("capture",): "capture:Capture",
}
ALIASES = {"demo": "capture"}
GROUPS = {"scenes": "generate, inspect and show scenes", "bench": "benchmarks (ratios against a baseline)",
          "data": "synthetic AVA-like and CPC-like sets (rated by the simulated panel)",
          "aesthetics": "train and evaluate the aesthetic model", "bank": "view banks and local thresholds",
          "agent": "agent files: export to / import from SB3 zips", "imitation": "the Imitation Learning baseline"}


def summary(words: tuple) -> str:
    """A command's one-line help: the first line of its class's docstring, read from the module's
    source (``autophoto --help`` imports no command)."""
    mod, cls = COMMANDS[words].split(":")
    spec = importlib.util.find_spec(f"{__package__}.{mod}")
    with open(spec.origin, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls)
    return (ast.get_docstring(node) or "").strip().splitlines()[0].rstrip(".")


def command_class(words: tuple):
    mod, cls = COMMANDS[words].split(":")
    return getattr(importlib.import_module(f"{__package__}.{mod}"), cls)


def overview(prefix: tuple = ()) -> str:
    """``autophoto [GROUP] --help``: the commands (of a group), each with its summary."""
    rows = []
    for words in COMMANDS:
        if words[: len(prefix)] != prefix:
            continue
        if not prefix and len(words) > 1 and words[0] in GROUPS:
            if (words[0], "*") not in [r[0] for r in rows]:
                rows.append(((words[0], "*"), GROUPS[words[0]]))
            continue
        rows.append((words, summary(words)))
    seen = []
    for w, text in rows:
        name = " ".join(x for x in w if x != "*") + (" ..." if w[-1] == "*" else "")
        seen.append(f"  {name:24s} {text}")
    title = "autophoto " + " ".join(prefix) if prefix else "autophoto"
    return (f"usage: {title} COMMAND [OPTIONS]  (`{title} COMMAND --help` for its options)\n\n"
            + ("AutoPhoto: aesthetic photo capture in MuJoCo homes\n\n" if not prefix else "")
            + "commands:\n" + "\n".join(seen))


def resolve(argv: list[str]) -> tuple[tuple, list[str]]:
    """``(command words, its options)`` of a command line; InputError for an unknown command."""
    argv = [ALIASES.get(argv[0], argv[0])] + argv[1:] if argv else argv
    for n in (2, 1):
        if tuple(argv[:n]) in COMMANDS:
            words = tuple(argv[:n])
            if n == 1:  # `autophoto study --db X analyze`: the word of a command of the group, misplaced
                late = [a for a in argv[1:] if (words[0], a) in COMMANDS]
                if late:
                    raise InputError(f"put `{late[0]}` right after `{words[0]}`: autophoto {words[0]} {late[0]} "
                                     f"[options] (the options before it are `autophoto {words[0]}`'s)")
            return words, argv[n:]
    prefix = tuple(a for a in argv[:1] if not a.startswith("-"))
    known = sorted({w[0] for w in COMMANDS} | set(ALIASES))
    if prefix and prefix[0] in GROUPS:
        subs = [w[1] for w in COMMANDS if w[0] == prefix[0]]
        raise InputError(f"autophoto {prefix[0]} takes a command: {', '.join(subs)} (autophoto {prefix[0]} --help)")
    raise InputError(f"unknown command {' '.join(argv[:1]) or '(none)'!r}; commands: {', '.join(known)} "
                     "(autophoto --help)")


def parse_command(argv: list[str]):
    """The command object of a command line (options parsed and checked; not run)."""
    from ._base import parse, set_command_line

    words, rest = resolve(argv)
    set_command_line(argv)
    cls = command_class(words)
    # a command whose defaults come from a preset (train --preset paper) picks them first
    default = cls.default_for(rest) if hasattr(cls, "default_for") else None
    return parse(cls, rest, "autophoto " + " ".join(words), default=default)


def help_text(words: tuple = (), columns: int = 100) -> str:
    """What ``autophoto WORDS --help`` prints (the overview for no words), ``columns`` wide."""
    import contextlib
    import io
    import os

    if not words:
        return overview()
    out, old = io.StringIO(), os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(columns)
    try:
        with contextlib.redirect_stdout(out):
            try:
                parse_command([*words, "--help"])
            except SystemExit:
                pass
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return out.getvalue()


def print_overview(argv: list[str]) -> bool:
    """Print the overview for ``autophoto``, ``autophoto --help`` or ``autophoto GROUP --help``;
    False when argv is a command line (or a group without ``--help``: :func:`resolve` says what it takes)."""
    helping = any(a in ("-h", "--help") for a in argv)
    words = tuple(a for a in argv if not a.startswith("-"))
    if not argv or (helping and not words):
        print(overview())
        return True
    if helping and len(words) == 1 and words[0] in GROUPS:
        print(overview(words))
        return True
    return False
