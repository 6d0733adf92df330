"""Files we load are data, never code (issue 11 items 1-2).

* An agent file, a training checkpoint or an SB3 zip with a pickled payload never runs it: SB3's
  own loader does (shown here, so the threat is real), autophoto's never unpickles.
* Every shipped artifact's card holds its SHA-256, and a corrupt copy is refused with a message
  naming the file and the command that regenerates it.
"""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import pytest
import torch

import autophoto  # noqa: F401
from autophoto._io import ArtifactError, sha256_file
from autophoto.aesthetics.model import load_weights
from autophoto.agents import network, ppo
from autophoto.agents.imitation import load_policy
from autophoto.agents.ppo import CheckpointError
from autophoto.cards import SHIPPED_DIR, read_card, verify_artifact

SHIPPED = sorted(p for p in SHIPPED_DIR.iterdir() if p.suffix == ".pt")
LOADERS = {"aesthetic-cpu.pt": load_weights, "aesthetic-cpu-ven.pt": load_weights, "agent-cpu.pt": ppo.load_agent,
           "imitation-cpu.pt": load_policy,
           # Table III's agents
           "ablate-full.pt": ppo.load_agent, "ablate-no-lstm.pt": ppo.load_agent, "ablate-five-actions.pt": ppo.load_agent}


class _Payload:
    """Unpickling this creates ``marker``: the stand-in for an attacker's code."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _evil_sb3_zip(src: Path, dest: Path, marker: Path) -> Path:
    """A copy of an SB3 zip whose ``data`` entry carries a payload in ``observation_space``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "data":
                d = json.loads(data)
                d["observation_space"][":serialized:"] = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
                data = json.dumps(d).encode()
            zout.writestr(item, data)
    return dest


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The shipped agent exported as an SB3 zip (the format people share)."""
    return ppo.export_sb3(ppo.load_agent(), tmp_path_factory.mktemp("sb3") / "agent.zip")


def test_a_pickled_payload_in_an_sb3_zip_never_runs(exported, tmp_path):
    from sb3_contrib import RecurrentPPO

    marker = tmp_path / "pwned"
    evil = _evil_sb3_zip(exported, tmp_path / "evil.zip", marker)
    # SB3's loader runs it (before any error): this is why autophoto never uses it on a user's file
    with pytest.raises(Exception):  # noqa: B017 - whatever SB3 raises once the payload ran
        RecurrentPPO.load(evil, device="cpu")
    assert marker.exists()
    marker.unlink()
    agent = ppo.load_agent(evil)  # policy.pth alone: the weights load, the payload does not run
    assert not marker.exists()
    ref = ppo.load_agent()
    for (k, v), (k2, v2) in zip(agent.model.state_dict().items(), ref.model.state_dict().items()):
        assert k == k2 and torch.equal(v, v2)


@pytest.mark.parametrize("loader", [ppo.load_agent, load_weights, load_policy, network.read_checkpoint])
def test_a_pickled_payload_in_a_torch_file_never_runs(loader, tmp_path):
    marker = tmp_path / "pwned"
    evil = tmp_path / "evil.pt"
    torch.save({"format": network.AGENT_FORMAT, "state_dict": _Payload(marker)}, evil)
    with pytest.raises((CheckpointError, ValueError), match="evil.pt"):
        loader(evil)
    assert not marker.exists()


def test_an_sb3_zip_that_is_not_an_autophoto_policy_says_what_is_read(tmp_path):
    z = tmp_path / "other.zip"
    with zipfile.ZipFile(z, "w") as f:
        f.writestr("data", "{}")
    with pytest.raises(CheckpointError, match="policy.pth"):
        ppo.load_agent(z)
    with zipfile.ZipFile(z, "w") as f:
        import io

        buf = io.BytesIO()
        torch.save({"some.weight": torch.zeros(2, 2)}, buf)
        f.writestr("policy.pth", buf.getvalue())
    with pytest.raises(CheckpointError, match="never its pickled members"):
        ppo.load_agent(z)


def test_a_policy_spec_out_of_bounds_is_refused(tmp_path):
    bad = tmp_path / "huge.pt"
    torch.save({"format": network.AGENT_FORMAT, "spec": {"obs_dim": 10**9, "n_actions": 9, "lstm": True},
                "state_dict": {}}, bad)
    with pytest.raises(CheckpointError, match="obs_dim"):
        ppo.load_agent(bad)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_artifact_has_a_card_with_its_sha256(path):
    card = json.loads(path.with_suffix(".json").read_text())
    assert card["sha256"] == sha256_file(path)
    assert card["command"].startswith("autophoto ")  # what regenerates it
    assert verify_artifact(path) == read_card(path) and read_card(path).sha256 == card["sha256"]


def test_every_shipped_artifact_has_a_loader_here():
    assert sorted(p.name for p in SHIPPED) == sorted(LOADERS)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_a_corrupt_copy_of_a_shipped_artifact_is_refused(path, tmp_path):
    copy = tmp_path / path.name
    shutil.copyfile(path, copy)
    shutil.copyfile(path.with_suffix(".json"), copy.with_suffix(".json"))
    LOADERS[path.name](copy)  # the intact copy loads
    data = bytearray(copy.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 4096] = bytes(b ^ 0xFF for b in data[mid:mid + 4096])  # flip 4 KB of tensor bytes
    copy.write_bytes(bytes(data))
    card = json.loads(copy.with_suffix(".json").read_text())
    with pytest.raises(ArtifactError) as e:
        LOADERS[path.name](copy)
    msg = str(e.value)
    assert str(copy) in msg and card["command"] in msg and "SHA-256" in msg


def test_a_shipped_artifact_whose_card_lost_its_checksum_is_refused(tmp_path, monkeypatch):
    import autophoto.cards as cards_mod

    monkeypatch.setattr(cards_mod, "SHIPPED_DIR", tmp_path)
    copy = tmp_path / "aesthetic-cpu.pt"
    shutil.copyfile(SHIPPED_DIR / copy.name, copy)
    card = json.loads((SHIPPED_DIR / "aesthetic-cpu.json").read_text())
    card.pop("sha256")
    copy.with_suffix(".json").write_text(json.dumps(card))
    with pytest.raises(ArtifactError, match="records no sha256"):
        load_weights(copy)
    copy.with_suffix(".json").write_text("{not json")
    with pytest.raises(ValueError, match="aesthetic-cpu.json"):  # a broken card names itself
        load_weights(copy)


# -- training checkpoints ------------------------------------------------------------------------


def _cfg(**kw):
    from autophoto.env.config import EnvConfig

    base = dict(preset="test", total_steps=32, n_envs=2, n_steps=16, n_minibatches=2, n_epochs=1, milestones=(),
                checkpoint_minutes=60.0,
                env=EnvConfig(scenes=(("apartments", 1000),), bank_size=60, size=32, max_actions=12))
    return ppo.AgentConfig(**{**base, **kw})


@pytest.mark.slow
def test_a_checkpoint_restores_weights_optimiser_counters_and_rng(scorer, tmp_path):
    out = tmp_path / "run"
    model, state = ppo.train(_cfg(), out, scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    ck = network.read_checkpoint(out / "checkpoints" / "latest.pt")  # weights_only: tensors and plain values
    assert json.loads(ck["counters"]["state_json"])["num_timesteps"] == 32 == ck["counters"]["num_timesteps"]
    env = ppo.make_env(_cfg(), scorer=scorer, bank_cache=tmp_path)
    fresh = ppo.make_model(_cfg(), env, device="cpu")
    network.restore_checkpoint(fresh, ck, "latest.pt")
    for (k, v), v2 in zip(model.policy.state_dict().items(), fresh.policy.state_dict().values()):
        assert torch.equal(v, v2), k
    o1, o2 = model.policy.optimizer.state_dict(), fresh.policy.optimizer.state_dict()
    assert all(torch.equal(o1["state"][i]["exp_avg"], o2["state"][i]["exp_avg"]) for i in o1["state"])
    assert fresh.num_timesteps == 32 and fresh._n_updates == model._n_updates
    assert torch.equal(torch.get_rng_state(), ck["rng"]["torch"])
    env.close()


@pytest.mark.slow
def test_a_legacy_sb3_checkpoint_resumes_through_its_tensors_only(scorer, tmp_path):
    out = tmp_path / "run"
    ppo.train(_cfg(), out, scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    ck = out / "checkpoints"
    # the layout of older runs: latest.zip (an SB3 zip, here with a payload) + state.json
    marker = tmp_path / "pwned"
    _evil_sb3_zip(ppo.export_sb3(ppo.load_agent(ck / "latest.pt"), tmp_path / "x.zip"), ck / "latest.zip", marker)
    (ck / "latest.pt").unlink()
    model, state = ppo.train(_cfg(total_steps=64), out, resume=True, scorer=scorer, bank_cache=tmp_path,
                             device="cpu", progress=False)
    assert model.num_timesteps == 64 and not marker.exists()


def test_cli_exports_and_imports_sb3_zips_without_unpickling(tmp_path, capsys):
    from autophoto import cli

    z = tmp_path / "agent.zip"
    assert cli.main(["agent", "export", "--out", str(z)]) == 0
    assert cli.main(["agent", "export", "--out", str(z)]) == 2  # never overwritten
    assert "exists" in capsys.readouterr().err
    marker = tmp_path / "pwned"
    evil = _evil_sb3_zip(z, tmp_path / "evil.zip", marker)
    back = tmp_path / "back.pt"
    assert cli.main(["agent", "import", "--zip", str(evil), "--out", str(back), "--scorer-hash", "abc"]) == 0
    assert not marker.exists()
    agent = ppo.load_agent(back)
    assert agent.scorer_hash == "abc" and agent.recurrent


def test_no_loading_path_of_the_package_can_unpickle():
    # pickle, cloudpickle and SB3's loaders are banned APIs (ruff TID251, pyproject.toml;
    # tests/test_lint.py). What ruff cannot see is an argument: every torch.load passes
    # weights_only=True, np.load never allows pickles, and no SB3 class picked at run time is loaded
    import re

    pkg = Path(autophoto.__file__).parent
    bad = []
    for f in pkg.rglob("*.py"):
        for n, line in enumerate(f.read_text().splitlines(), 1):
            code = line.split("#")[0]
            if ("torch.load(" in code and "weights_only=True" not in code) or "allow_pickle=True" in code \
                    or re.search(r"algo_class\([^)]*\)\.load\(", code):
                bad.append(f"{f.relative_to(pkg)}:{n}: {line.strip()}")
    assert not bad, bad
