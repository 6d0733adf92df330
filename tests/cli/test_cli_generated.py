"""The command line is generated: every command is a dataclass whose docstring is its help and
whose fields are its options; the package's modules stay thin; ``autophoto --help`` is fast."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

from autophoto import cli

ROOT = Path(__file__).resolve().parents[2]


def _flag(f: dataclasses.Field) -> str:
    name = f.name.replace("_", "-")
    return f"--no-{name}" if f.default is True else f"--{name}"


def test_every_command_is_a_dataclass_whose_fields_are_its_options():
    for words in cli.COMMANDS:
        cls = cli.command_class(words)
        assert dataclasses.is_dataclass(cls) and callable(cls.run), words
        text = cli.help_text(words, columns=400)
        assert cli.summary(words) in " ".join(text.split()), words  # the help is the docstring's
        for f in dataclasses.fields(cls):
            if dataclasses.is_dataclass(f.type) or f.name in ("agent", "imitation", "grid", "env"):
                continue  # a config: its own fields are the options (tested with the configs)
            if f.name == "results" and words == ("compare",):
                assert "RESULTS.json" in text  # the positional files
                continue
            assert _flag(f) in text, (words, f.name)


def test_the_configs_fields_are_options_of_the_commands_that_take_them():
    from autophoto.agents.config import AgentConfig, ImitationConfig
    from autophoto.evaluation.ablate import AblationConfig

    for words, cfg, prefix in ((("train",), AgentConfig, "--"), (("imitation", "train"), ImitationConfig, "--"),
                               (("ablate",), AblationConfig, "--"), (("ablate",), AgentConfig, "--agent.")):
        text = cli.help_text(words, columns=400)
        for f in dataclasses.fields(cfg):
            if f.name in ("env", "agent"):
                continue
            default = getattr(cfg(), f.name)
            name = f.name.replace("_", "-")
            flag = prefix + (f"no-{name}" if default is True else name)
            assert flag in text, (words, flag)


def test_the_cli_package_is_thin():
    for path in sorted((ROOT / "autophoto" / "cli").glob("*.py")):
        n = len(path.read_text(encoding="utf-8").splitlines())
        assert n <= 200, f"{path.name} has {n} lines: a command module parses, calls one library function, prints"


def test_the_overview_imports_no_command_and_no_torch():
    code = ("import sys, io, contextlib\nfrom autophoto import cli\nwith contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert cli.main(['--help']) == 0\n"
            "mods = sorted(m for m in sys.modules if m.startswith('autophoto.cli.'))\n"
            "print(' '.join(mods)); print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    mods, torch = out.stdout.split("\n")[:2]
    assert set(mods.split()) <= {"autophoto.cli._registry", "autophoto.cli._base", "autophoto.cli._types",
                                 "autophoto.cli._paths"}, mods
    assert torch == "False"


def test_unknown_commands_and_groups_say_what_there_is(capsys):
    from conftest import cli_error

    err = cli_error(["trian"], capsys, one_line=True)
    assert "unknown command 'trian'" in err and "train" in err and "evaluate" in err
    err = cli_error(["bench"], capsys, one_line=True)
    assert "autophoto bench takes a command: render, env, decide, train" in err
    assert cli.main(["bench", "--help"]) == 0 and "bench render" in capsys.readouterr().out
