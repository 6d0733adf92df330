"""Inputs that would start long work, or crash in it, are refused first, in one line naming the
file or flag, the problem and the fix.

Each check fires before any view bank is built, episode run or photograph rendered, so every test
here takes a second or two."""

from __future__ import annotations

import pytest

from autophoto import cli


def _usage_error(argv, capsys) -> str:
    """argparse's error for ``argv`` (exit 2), as printed."""
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2
    return capsys.readouterr().err


def _error(argv, capsys) -> str:
    """The one-line ``autophoto: error: ...`` of ``argv`` (exit 2, no traceback)."""
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "autophoto: error: " in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    return err


@pytest.fixture()
def no_work(monkeypatch, tmp_path):
    """Every command's work replaced by a failure: an input that is not refused at parse time fails
    the test at once, instead of starting the work. Runs in ``tmp_path``."""
    monkeypatch.chdir(tmp_path)
    for name in dir(cli):
        if name.startswith("cmd_"):
            monkeypatch.setattr(cli, name, lambda args, name=name: pytest.fail(f"{name} started"))


# ------------------------------------------------------------------------------ --set ranges
@pytest.mark.parametrize("command", [["train", "--out", "x"], ["evaluate"], ["capture"], ["study"],
                                     ["imitation", "train", "--out", "x"], ["ablate", "--out", "x"]])
@pytest.mark.parametrize("setting, words", [
    ("max_actions=-5", "max_actions must be an integer in [1, 10000]"),
    ("bank_size=1000000000", "bank_size must be an integer in [2, 100000]"),
    ("tau_radius=0", "tau_radius must be a number in (0, 100]"),
    ("reward.success=1e9", "reward.success must be a number in [-100, 100]"),
])
def test_set_values_out_of_their_range_are_refused_at_parse_time(command, setting, words, no_work, capsys):
    err = _usage_error([*command, "--set", setting], capsys)
    assert "argument --set" in err and words in err and "out of range" in err


def test_the_ranges_are_envconfigs_own_and_the_parser_reads_them():
    from autophoto.env import settings as S
    from autophoto.env.config import RANGES, EnvConfig
    from autophoto.env.rewards import RewardConfig

    assert set(RANGES) <= set(S.keys()) and S.ranges() == RANGES
    for key, r in RANGES.items():
        head, _, sub = key.rpartition(".")
        default = getattr(RewardConfig() if head else EnvConfig(), sub)
        assert r.contains(default), key  # the defaults lie in range
        with pytest.raises(S.SettingError, match=rf"{key} must be {r.describe()[:10]}"):
            S.parse_assignment(f"{key}={r.hi * 10 + 1}")
    # Python users get the same refusal from the dataclasses themselves
    with pytest.raises(ValueError, match=r"max_actions must be an integer in \[1, 10000\], got -5"):
        EnvConfig(max_actions=-5)
    with pytest.raises(ValueError, match=r"bank_size must be an integer in \[2, 100000\], got True"):
        EnvConfig(bank_size=True)
    with pytest.raises(ValueError, match=r"success must be a number in \[-100, 100\], got inf"):
        RewardConfig(success=float("inf"))
    assert S.parse_assignment("max_actions=50") == ("max_actions", 50)
