"""Cards (autophoto.cards): every shipped card reads into its typed model, an older card is read by
migrating it, a broken or foreign card is refused in one line naming the file, and ``ship`` writes
an artifact and its card atomically, never over a file autophoto did not ship."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from autophoto import cards
from autophoto._io import sha256_file
from autophoto.errors import ArtifactError, AutoPhotoError, InputError, MissingFileError, OutputExistsError

WEIGHTS = Path(cards.SHIPPED_DIR)
SHIPPED_CARDS = sorted(WEIGHTS.glob("*.json"))
#: what each shipped card is, by its name
KIND_OF = {"agent-cpu": "agent", "ablate-full": "agent", "ablate-no-lstm": "agent", "ablate-five-actions": "agent",
           "imitation-cpu": "imitation", "aesthetic-cpu": "aesthetic", "aesthetic-cpu-ven": "aesthetic",
           "table2": "table2", "table3": "table3", "loss-ablation": "loss-ablation"}


def test_every_shipped_card_is_named_here():
    assert sorted(p.stem for p in SHIPPED_CARDS) == sorted(KIND_OF)


@pytest.mark.parametrize("path", SHIPPED_CARDS, ids=lambda p: p.name)
def test_every_shipped_card_reads_into_its_model(path):
    raw = json.loads(path.read_text(encoding="utf-8"))
    card = cards.read_card(path)
    kind = KIND_OF[path.stem]
    assert card.kind == kind and type(card) is cards.KINDS[kind] and card.schema_version == cards.SCHEMA
    assert card.model_extra == {}, "a field of a shipped card that its model does not name"
    # nothing is lost or changed: the card as written is the file's object, with its schema and kind
    out = card.to_json()
    assert list(out)[:2] == ["schema", "kind"]
    assert {k: v for k, v in out.items() if k not in ("schema", "kind")} == {k: v for k, v in raw.items() if k != "kind"}
    artifact = next(p for p in WEIGHTS.glob(f"{path.stem}.*") if p.suffix in (".pt", ".gz"))
    assert card.sha256 == sha256_file(artifact) and cards.verify_artifact(artifact) == card


def _old_aesthetic_card() -> dict:
    """The shipped aesthetic model's card in the form of schema 1 before ``made_in_world``: no
    ``schema``, ``kind`` "aesthetic-model", the world it was made in as ``world``."""
    raw = json.loads((WEIGHTS / "aesthetic-cpu.json").read_text(encoding="utf-8"))
    raw.pop("made_in_world")
    raw.pop("history")
    assert raw["kind"] == "aesthetic-model" and "schema" not in raw
    return {**raw, "world": 2}


def test_a_card_of_the_older_form_is_read_by_migrating_it(tmp_path):
    old = tmp_path / "aesthetic-old.json"
    old.write_text(json.dumps(_old_aesthetic_card()))
    card = cards.read_card(old)
    assert type(card) is cards.AestheticCard and card.kind == "aesthetic" and card.schema_version == cards.SCHEMA
    assert card.made_in_world == 2 and "world" not in card.to_json() and card.model_extra == {}
    assert card.table1 == _old_aesthetic_card()["table1"]
    cards.write_card(old, card)  # written back: the current form, read as it was written
    written = json.loads(old.read_text())
    assert written["schema"] == cards.SCHEMA and written["kind"] == "aesthetic" and "world" not in written
    assert cards.read_card(old) == card
    # an agent card of schema 1 (no kind) is told by its format
    agent = json.loads((WEIGHTS / "agent-cpu.json").read_text())
    (tmp_path / "a.json").write_text(json.dumps({k: v for k, v in agent.items() if k != "made_in_world"}))
    assert type(cards.read_card(tmp_path / "a.pt")) is cards.AgentCard


@pytest.mark.parametrize("content, why", [
    ("{broken", "not valid JSON"),
    ("[1]", "a card must be a JSON object"),
    ('{"metrics": [1, 2]}', "its 'metrics' must be an object (name -> value), got a list"),
    ('{"schema": 9, "kind": "agent"}', "written by a later autophoto"),
    ('{"schema": 2, "kind": "agent", "steps": "many"}', "its 'steps' must be an integer"),
    ('{"schema": 2, "kind": "table2", "sha256": "abc"}', "its 'sha256' must be 64 hexadecimal digits"),
    ('{"kind": "aesthetic-model", "seed": true}', "'seed'"),
])
def test_a_broken_or_foreign_card_gives_one_error_naming_the_file(content, why, tmp_path):
    path = tmp_path / "x.json"
    path.write_text(content)
    with pytest.raises(AutoPhotoError) as e:
        cards.read_card(tmp_path / "x.pt")
    assert isinstance(e.value, InputError) and str(path) in str(e.value) and why in str(e.value)
    assert "\n" not in str(e.value) and "pydantic" not in str(e.value)
    with pytest.raises(MissingFileError, match="no card there"):
        cards.read_card(tmp_path / "none.pt")
    assert cards.read_card(tmp_path / "none.pt", required=False) is None


@pytest.mark.parametrize("path", SHIPPED_CARDS, ids=lambda p: p.name)
def test_write_then_read_is_the_same_card(path, tmp_path):
    card = cards.read_card(path)
    cards.write_card(tmp_path / path.name, card)
    back = cards.read_card(tmp_path / path.name)
    assert back == card and back.to_json() == card.to_json()
    first = (tmp_path / path.name).read_bytes()
    cards.write_card(tmp_path / path.name, back)
    assert (tmp_path / path.name).read_bytes() == first  # the same bytes each time


def test_record_metrics_merges_into_the_typed_card(tmp_path):
    path = tmp_path / "agent-cpu.json"
    path.write_bytes((WEIGHTS / "agent-cpu.json").read_bytes())
    before = cards.read_card(path)
    after = cards.record_metrics(path, {"preference_study": {"mean": 0.6}})
    assert after.metrics == {**before.metrics, "preference_study": {"mean": 0.6}}
    assert cards.read_card(path) == after and list(after.to_json())[2:] == list(before.to_json())[2:]
    assert after.sha256 == before.sha256  # the artifact did not change
    (tmp_path / "bad.json").write_text('{"metrics": "none"}')
    with pytest.raises(InputError, match="bad.json: its 'metrics' must be an object"):
        cards.record_metrics(tmp_path / "bad.json", {"table2": {}})
    assert (tmp_path / "bad.json").read_text() == '{"metrics": "none"}'


def _files(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_ship_writes_the_artifact_and_its_checksummed_card(tmp_path):
    dest = tmp_path / "w" / "agent.pt"
    out = cards.ship("agent", b"weights v1", dest, {"command": "autophoto train x", "config": {"seed": 3}, "seed": 3})
    card = cards.read_card(out)
    assert dest.read_bytes() == b"weights v1" and type(card) is cards.AgentCard
    assert card.sha256 == sha256_file(dest) and card.artifact == "agent.pt" and card.versions["autophoto"]
    assert card.command == "autophoto train x" and cards.verify_artifact(dest) == card
    # its own file is replaced (a copy of a file, a writer that embeds the card)
    src = tmp_path / "src.pt"
    src.write_bytes(b"weights v2")
    cards.ship("agent", src, dest, card.replace(notes="again"))
    assert dest.read_bytes() == b"weights v2" and cards.read_card(dest).notes == "again"
    seen = {}
    cards.ship("agent", lambda f, c: (seen.update(c), f.write(b"v3")), dest, {"command": "c"})
    assert seen["kind"] == "agent" and "sha256" not in seen
    assert json.loads(dest.with_suffix(".json").read_text()) == {**seen, "sha256": sha256_file(dest)}
    with pytest.raises(InputError, match="already at"):
        cards.ship("agent", dest, dest, {})
    with pytest.raises(InputError, match="unknown artifact kind 'model'"):
        cards.ship("model", b"", tmp_path / "m.pt", {})


@pytest.mark.parametrize("theirs", [None, {"name": "my notes"}, "{not json"])
def test_ship_refuses_a_file_it_did_not_ship(theirs, tmp_path):
    dest = tmp_path / "agent.pt"
    dest.write_bytes(b"the user's own file")
    if theirs is not None:
        dest.with_suffix(".json").write_text(theirs if isinstance(theirs, str) else json.dumps(theirs))
    before = _files(tmp_path)
    with pytest.raises(OutputExistsError, match="not replaced") as e:
        cards.ship("agent", b"new", dest, {"command": "c"})
    assert str(dest) in str(e.value) or str(dest.with_suffix(".json")) in str(e.value)
    assert _files(tmp_path) == before  # nothing written, no temporary left
    # a card autophoto wrote for another kind of artifact is not replaced by this kind either
    other = tmp_path / "t" / "table2.gz"
    cards.ship("table2", b"results", other, {"command": "c"})
    with pytest.raises(OutputExistsError, match="shipped table2, not a table3"):
        cards.ship("table3", b"x", other, {})


def test_ship_is_atomic_when_it_fails(tmp_path, monkeypatch):
    dest = tmp_path / "imitation.pt"
    cards.ship("imitation", b"old", dest, {"command": "c"})
    before = _files(tmp_path)

    def broken(f, card):
        f.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        cards.ship("imitation", broken, dest, {"command": "c"})
    assert _files(tmp_path) == before  # the old artifact and card, no temporary
    # killed between the card and the rename: the card names the new file, so the old one is
    # refused when loaded, and shipping again is allowed (the card is autophoto's)
    real = os.replace

    def killed(a, b):  # the card's rename goes through, the artifact's does not
        if Path(b) == dest:
            raise KeyboardInterrupt
        real(a, b)

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        cards.ship("imitation", b"new", dest, {"command": "c"})
    monkeypatch.setattr(os, "replace", real)
    assert dest.read_bytes() == b"old"
    with pytest.raises(ArtifactError, match="does not match its card"):
        cards.verify_artifact(dest)
    cards.ship("imitation", b"new", dest, {"command": "c"})
    assert cards.verify_artifact(dest).sha256 == sha256_file(dest) and dest.read_bytes() == b"new"
    assert sorted(_files(tmp_path)) == ["imitation.json", "imitation.pt"]


def test_a_results_file_of_another_schema_is_refused_naming_it(tmp_path):
    from autophoto.evaluation import protocol as P
    from autophoto.evaluation.results import PROTOCOL, read_results

    rec = dict(scene="lofts/2000", family="lofts", scene_seed=2000, episode=0, start_pose=[1.0, 1.0, 0.0],
               final_pose=[1.0, 1.0, 90.0], start_score=1.0, final_score=2.0, tau=1.5, success=True,
               better_than_init=True, steps=2, probes=0, collisions=0, forced_capture=False)
    res = {"config": {"protocol": PROTOCOL, "scenes": [["lofts", 2000]]}, "episodes": {"random": [rec]}}
    path = P.save_results(res, tmp_path / "r.json")
    assert P.PROTOCOL == PROTOCOL and read_results(path)["config"]["protocol"] == PROTOCOL
    P.save_results({**res, "config": {**res["config"], "protocol": "autophoto-eval-v9"}}, path)
    with pytest.raises(InputError, match=f"r.json: config.protocol: must be '{PROTOCOL}'"):
        read_results(path)
