"""The shipped Table II (weights/table2.gz): every method at the paper's 100
episodes a scene, consistent with the cards of the artifacts it measured, checked against its own
card before it is read; and the gzipped results format it uses (bounded when inflated)."""

from __future__ import annotations

import gzip
import json

import pytest

from autophoto._io import ArtifactError
from autophoto.cards import read_card, verify_artifact
from autophoto.evaluation import protocol as P
from autophoto.paths import shipped

T2 = P.load_shipped_table2()


def test_it_holds_every_method_at_100_episodes_from_the_standard_starts():
    assert T2 is not None
    cfg = T2["config"]
    assert cfg["episodes_per_scene"] == 100 and cfg["seed"] == 0 and cfg["env_kwargs"] == {}
    assert sorted(map(tuple, cfg["scenes"])) == sorted(P.scene_keys(list(P.STANDARD_SPLITS)))
    assert set(T2["methods"]) == {"random", "rule-of-thirds", "greedy", "greedy@actions", "keyframe", "imitation",
                                  "autophoto"}
    for m, recs in T2["episodes"].items():
        assert len(recs) == 3800 and "trajectory" not in recs[0] and "final_pose" in recs[0], m
        assert P.summarize(recs)["success_rate"] == pytest.approx(T2["methods"][m]["all"]["success_rate"]), m


@pytest.mark.parametrize("scene", [("apartments", 1009), ("apartments", 1016), ("lofts", 2003)])
def test_its_starts_are_the_protocols(scene):
    """Every method's episode k of a home starts from the protocol's start state k of that home
    (the homes' navigators draw them; apartments 1009 and 1016 are sparsely furnished)."""
    want = [[round(st["pose"].x, 6), round(st["pose"].y, 6), int(st["pose"].yaw_deg)]
            for st in P.start_states(scene, 100, 0)]
    name = f"{scene[0]}/{scene[1]}"
    for m, recs in T2["episodes"].items():
        got = sorted((r["episode"], r["start_pose"]) for r in recs if r["scene"] == name)
        assert [[round(p[0], 6), round(p[1], 6), int(p[2])] for _, p in got] == want, m


@pytest.mark.slow
def test_it_agrees_with_the_cards_of_what_it_measured():
    from autophoto.env.photo_env import default_scorer

    assert T2["config"]["scorer_hash"] == default_scorer().hash
    for kind, method in (("agent", "autophoto"), ("imitation", "imitation")):
        card = read_card(shipped(kind)).metrics["table2"][method]
        for fam in ("apartments", "lofts"):
            assert T2["methods"][method]["families"][fam]["success_rate"] == pytest.approx(
                card[fam]["success_rate"]), (kind, fam)
    own = read_card(P.shipped_table2_path())
    assert own.metrics["table2"]["autophoto"]["lofts"]["n"] == 1800 and own.command.count("autophoto evaluate") == 6


def test_a_corrupt_copy_is_refused_before_it_is_read(tmp_path):
    src = P.shipped_table2_path()
    from conftest import corrupted_copy

    assert verify_artifact(src, required=True).artifact == src.name
    copy = corrupted_copy(src, tmp_path)
    with pytest.raises(ArtifactError, match="does not match its card"):
        verify_artifact(copy, required=True)


def test_gzipped_results_round_trip_and_are_bounded(tmp_path, monkeypatch):
    small = {"config": {"seed": 0}, "versions": {}, "methods": {}, "episodes": {"random": [{"success": True}]}}
    path = P.save_results(small, tmp_path / "t2.gz")
    assert path.read_bytes()[:2] == b"\x1f\x8b" and P.load_results(path) == small
    assert P.save_results(small, tmp_path / "again.gz").read_bytes() == path.read_bytes()  # reproducible bytes
    (tmp_path / "bomb.gz").write_bytes(gzip.compress(b" " * 4096 + json.dumps(small).encode()))
    monkeypatch.setattr(P, "MAX_RESULTS_BYTES", 1024)
    with pytest.raises(ValueError, match="inflates past"):
        P.load_results(tmp_path / "bomb.gz")
    (tmp_path / "bad.gz").write_bytes(b"\x1f\x8b not gzip")
    with pytest.raises(ValueError, match="not a readable results file"):
        P.load_results(tmp_path / "bad.gz")
    with pytest.raises(FileNotFoundError):
        P.load_results(tmp_path / "missing.gz")


def test_every_record_says_whether_its_capture_beats_the_whole_homes_threshold():
    for m, recs in T2["episodes"].items():
        assert all(r["success_scene"] == (r["final_score"] > r["scene_tau"]) for r in recs), m
        taus = {}
        for r in recs:
            taus.setdefault(r["scene"], set()).add(r["scene_tau"])
        assert all(len(t) == 1 for t in taus.values()), m  # one threshold a home
    for m, v in T2["methods"].items():
        for fam, s in v["families"].items():
            assert 0.0 <= s["success_scene_rate"] <= 1.0 and s["mean_distance_m"] >= 0.0, (m, fam)
    assert "above scene-wide tau" in read_card(P.shipped_table2_path()).metrics["places_markdown"]


@pytest.mark.slow
def test_a_homes_scene_wide_threshold_is_re_measured_from_a_fresh_bank(tmp_path):
    """The bank of one loft, built anew with the shipped model, gives the recorded tau."""
    from autophoto.env.photo_env import default_scorer

    one = {**T2, "config": {**T2["config"], "scenes": [["lofts", 2003]]}}
    tau = P.scene_taus(one, default_scorer(), bank_cache=tmp_path, progress=False)["lofts/2003"]
    (recorded,) = {r["scene_tau"] for r in T2["episodes"]["autophoto"] if r["scene"] == "lofts/2003"}
    assert recorded == pytest.approx(tau, abs=1e-4)


def test_the_demo_photographs_the_agents_usual_episode_in_an_unseen_loft():
    from pathlib import Path

    from autophoto.constants import DEMO_FAMILY, DEMO_SEED, DEMO_START
    from autophoto.evaluation.capture import representative_start

    assert DEMO_FAMILY == "lofts" and representative_start(T2) == (DEMO_SEED, DEMO_START)
    makefile = (Path(__file__).resolve().parents[2] / "Makefile").read_text()
    assert f"capture --family {DEMO_FAMILY} --seed {DEMO_SEED} --start {DEMO_START} " in makefile


def test_the_representative_start_is_the_median_gain_of_the_usual_outcome():
    from autophoto.evaluation.capture import representative_start

    def rec(seed, ep, start, final, success, steps=5, family="lofts"):
        return {"family": family, "scene_seed": seed, "episode": ep, "start_score": start, "final_score": final,
                "success": success, "steps": steps}

    recs = [rec(1, 0, 0.0, 3.0, True), rec(1, 1, 0.0, 1.0, True), rec(2, 0, 0.0, 2.0, True, steps=9),
            rec(2, 1, 0.0, 2.0, True, steps=4), rec(3, 0, 0.0, 9.0, False), rec(4, 0, 0.0, 5.0, True, family="x")]
    # successes are the majority: gains 3, 1, 2, 2 -> median 2; the tie goes to the fewer steps
    assert representative_start({"episodes": {"autophoto": recs}}) == (2, 1)
    fails = [rec(1, k, 0.0, 0.1 * k, False) for k in range(5)] + [rec(9, 0, 0.0, 0.2, True)]
    assert representative_start({"episodes": {"autophoto": fails}}) == (1, 2)  # failures usual: their median
    with pytest.raises(ValueError, match="no episodes of 'autophoto' in 'lofts'"):
        representative_start({"episodes": {"autophoto": [recs[-1]]}})
