"""Evaluation protocol (Table II), the simulated user study, and the evaluation figures."""

from __future__ import annotations

import json
import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import autophoto  # noqa: F401,E402
from autophoto.agents.common import capture, move  # noqa: E402
from autophoto.evaluation import protocol as P  # noqa: E402
from autophoto.evaluation.study import pairs_from_records, preference_study  # noqa: E402
from autophoto.world.navigation import Pose  # noqa: E402

SCENE = ("apartments", 1000)


@pytest.fixture(scope="module")
def banks(tmp_path_factory):
    return tmp_path_factory.mktemp("banks")


class CaptureNow:
    def __init__(self):
        self.calls = 0

    def run_episode(self, env, budget, rng):
        self.calls += 1
        return capture(env, budget)


class ForwardThenCapture:
    """Moves forward (and, at random, turns): uses the rng, so determinism is tested."""

    def __init__(self, fail_at: int | None = None):
        self.calls, self.fail_at = 0, fail_at

    def run_episode(self, env, budget, rng):
        self.calls += 1
        if self.fail_at is not None and self.calls >= self.fail_at:
            raise RuntimeError("interrupted")  # an interrupted run
        move(env, 0, budget)
        if rng.random() < 0.5:
            move(env, 1, budget)
        return capture(env, budget)


class VecMethod:
    """A learned-agent stand-in: spreads the start states over all sub-envs."""

    def run_vec(self, vec, starts):
        n = len(vec.envs)
        out = [None] * len(starts)
        for i, env in enumerate(vec.envs):
            idx = list(range(i, len(starts), n))
            env.start_states, env._start_idx = [starts[j] for j in idx], 0
            for j in idx:
                env.reset()
                env.step(2)
                out[j] = env.step(3)[4]
        return out


def _run(scorer, banks, methods, checkpoint=None, **kw):
    """``evaluate`` of a small config (``kw``: other EvalConfig fields, or eval_config's settings)."""
    base = dict(episodes_per_scene=3, seed=0, bank_size=60, size=32, n_envs=2)
    base.update(kw)
    config = P.eval_config(base.pop("scenes", [SCENE]), **base)
    return P.evaluate(methods, config, scorer=scorer, bank_cache=banks, checkpoint=checkpoint, progress=False)


# ------------------------------------------------------------------------------ summaries
def test_summarize_maths():
    recs = [dict(success=s, better_than_init=b, steps=st, start_score=5.0, final_score=f, collisions=c, probes=p)
            for s, b, st, f, c, p in [(True, True, 3, 6.0, 0, 2), (False, True, 1, 5.5, 1, 0),
                                      (False, False, 5, 4.0, 0, 0), (False, False, 7, 5.0, 3, 2)]]
    s = P.summarize(recs)
    assert s["n"] == 4 and s["success_rate"] == 0.25
    assert s["success_se"] == pytest.approx(math.sqrt(0.25 * 0.75 / 4))
    assert s["better_than_init_rate"] == 0.5 and s["median_steps"] == 4.0 and s["mean_steps"] == 4.0
    assert s["mean_score_gain"] == pytest.approx((1.0 + 0.5 - 1.0 + 0.0) / 4)
    assert s["mean_collisions"] == 1.0 and s["mean_probes"] == 1.0
    assert P.summarize([])["n"] == 0 and P.summarize([])["success_rate"] is None


# ------------------------------------------------------------------------------ evaluate
@pytest.mark.slow
def test_evaluate_schema_shared_starts_and_determinism(scorer, banks):
    res = _run(scorer, banks, {"random": CaptureNow(), "greedy": ForwardThenCapture(), "autophoto": VecMethod()})
    assert set(res) == {"config", "versions", "methods", "episodes"}
    assert {"python", "torch", "mujoco", "gymnasium", "stable_baselines3", "sb3_contrib", "autophoto"} <= set(
        res["versions"])
    cfg = res["config"]
    assert cfg["scenes"] == [list(SCENE)] and cfg["episodes_per_scene"] == 3 and cfg["scorer_hash"] == scorer.hash
    assert cfg["methods"]["autophoto"]["api"] == "run_vec" and cfg["methods"]["random"]["api"] == "run_episode"
    for m in ("random", "greedy", "autophoto"):
        assert set(res["methods"][m]) == {"families", "scenes", "all"}
        assert res["methods"][m]["families"]["apartments"]["n"] == 3
        rec = res["episodes"][m][0]
        for k in ("scene", "start_pose", "final_pose", "start_score", "final_score", "tau", "success",
                  "better_than_init", "steps", "probes", "collisions", "forced_capture", "trajectory",
                  "scene_tau", "success_scene"):
            assert k in rec
        assert all(r["success_scene"] == (r["final_score"] > r["scene_tau"]) for r in res["episodes"][m])
        assert len({r["scene_tau"] for r in res["episodes"][m]}) == 1  # one threshold for the whole scene
    # every method started from the protocol's start poses, with the same start scores
    want = [list(st["pose"]) for st in P.start_states(SCENE, 3, 0)]
    for m in res["episodes"]:
        assert [r["start_pose"] for r in res["episodes"][m]] == want
        assert [r["start_score"] for r in res["episodes"][m]] == [r["start_score"] for r in res["episodes"]["random"]]
    assert all(r["steps"] == 1 and r["final_pose"] == r["start_pose"] for r in res["episodes"]["random"])
    assert all(r["steps"] >= 2 and len(r["trajectory"]) == r["steps"] for r in res["episodes"]["greedy"])
    json.loads(P.dumps_results(res))  # strict JSON
    again = _run(scorer, banks, {"random": CaptureNow(), "greedy": ForwardThenCapture(), "autophoto": VecMethod()})
    assert P.dumps_results(again) == P.dumps_results(res)
    other = [list(st["pose"]) for st in P.start_states(SCENE, 3, 1)]
    assert other != want


@pytest.mark.slow
def test_checkpoint_resume_and_mismatch(scorer, banks, tmp_path):
    ck = tmp_path / "ck.json"
    with pytest.raises(RuntimeError, match="interrupted"):  # during the second method's block
        _run(scorer, banks, {"random": CaptureNow(), "greedy": ForwardThenCapture(fail_at=2)}, checkpoint=ck)
    saved = json.loads(ck.read_text())
    assert saved["completed"] == [["apartments/1000", "random"]]
    a, b = CaptureNow(), ForwardThenCapture()
    res = _run(scorer, banks, {"random": a, "greedy": b}, checkpoint=ck)
    assert a.calls == 0 and b.calls == 3  # the completed block was skipped
    fresh = _run(scorer, banks, {"random": CaptureNow(), "greedy": ForwardThenCapture()})
    assert P.dumps_results(res) == P.dumps_results(fresh)
    c = CaptureNow()
    _run(scorer, banks, {"random": c, "greedy": ForwardThenCapture()}, checkpoint=ck)
    assert c.calls == 0
    with pytest.raises(ValueError, match="delete"):
        _run(scorer, banks, {"random": CaptureNow()}, checkpoint=ck, episodes_per_scene=2)
    with pytest.raises(ValueError, match="budget_limit"):
        _run(scorer, banks, {"random": CaptureNow()}, checkpoint=ck, budget_limit=8)


# ------------------------------------------------------------------------------ tables and merge
def _synthetic_results():
    rng = np.random.default_rng(0)
    blocks = {}
    scenes = ["apartments/1000", "lofts/2000"]
    for m, p in (("autophoto", 0.8), ("random", 0.13), ("my-variant", 0.5), ("greedy", 0.56)):
        for s in scenes:
            fam, seed = s.split("/")
            blocks[(s, m)] = [dict(scene=s, family=fam, scene_seed=int(seed), episode=i, start_pose=[0.0, 0.0, 0],
                                   final_pose=[0.5, 0.0, 10], start_score=5.0, final_score=5.0 + rng.normal(),
                                   tau=5.5, success=bool(rng.random() < p), better_than_init=bool(rng.random() < p),
                                   steps=int(rng.integers(1, 30)), probes=0, collisions=0, forced_capture=False,
                                   trajectory=[[0.0, 0.0, 0], [0.5, 0.0, 10]]) for i in range(20)]
    cfg = dict(protocol=P.PROTOCOL, scenes=[["apartments", 1000], ["lofts", 2000]], episodes_per_scene=20, seed=0,
               budget_rule="moves", budget_limit=16, scorer_hash="x", bank_size=60, size=32, env_kwargs={},
               n_envs=1, methods={})
    return P._assemble(cfg, {"python": "3"}, blocks, ["autophoto", "random", "my-variant", "greedy"], scenes), blocks


def test_table2_markdown_and_merge():
    res, blocks = _synthetic_results()
    md = P.table2_markdown(res)
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and not ln.startswith("| Method")]
    assert [r.split("|")[1].strip() for r in rows] == ["Random", "Greedy", "AutoPhoto", "my-variant"]
    assert "apartments (Gibson stand-in)" in md and "lofts (Replica stand-in)" in md and "±" in md
    assert "81.7 ± 0.9 / 77.8 ± 1.0" in md and "IROS 2021" in md
    s = res["methods"]["random"]["families"]["apartments"]
    assert f"{100 * s['success_rate']:.1f} ± {100 * s['success_se']:.1f}" in rows[0]
    assert "paper" not in P.table2_markdown(res, paper=False).splitlines()[0]
    # split by family, merge back
    parts = []
    for fam, sc in (("apartments", "apartments/1000"), ("lofts", "lofts/2000")):
        r = json.loads(json.dumps(res))
        r["config"]["scenes"] = [[fam, int(sc.split("/")[1])]]
        r["episodes"] = {m: [x for x in v if x["scene"] == sc] for m, v in r["episodes"].items()}
        parts.append(r)
    merged = P.merge_results(*parts)
    assert merged["methods"] == json.loads(json.dumps(res["methods"]))
    bad = json.loads(json.dumps(parts[1]))
    bad["config"]["seed"] = 1
    with pytest.raises(ValueError, match="seed"):
        P.merge_results(parts[0], bad)


def test_where_the_captures_are_distance_and_the_scene_wide_threshold():
    res, _ = _synthetic_results()
    s = res["methods"]["random"]["families"]["apartments"]
    assert s["mean_distance_m"] == pytest.approx(0.5) and s["success_scene_rate"] is None  # not recorded then
    assert "| Random | 0.50 | 0.50 | — | — |" in P.table2_places_markdown(res)
    taus = {"apartments/1000": 5.0, "lofts/2000": 9.0}
    wide = P.add_scene_wide(res, taus)
    recs = wide["episodes"]["autophoto"]
    assert all(r["success_scene"] == (r["final_score"] > taus[r["scene"]]) for r in recs)
    apt = [r for r in recs if r["family"] == "apartments"]
    q = np.mean([r["final_score"] > 5.0 for r in apt])
    fam = wide["methods"]["autophoto"]["families"]
    assert fam["apartments"]["success_scene_rate"] == pytest.approx(q) and 0 < q < 1
    assert fam["lofts"]["success_scene_rate"] == 0.0  # nothing beats 9 here
    assert fam["apartments"]["success_rate"] == res["methods"]["autophoto"]["families"]["apartments"]["success_rate"]
    md = P.table2_places_markdown(wide)
    assert "above scene-wide tau (%)" in md.splitlines()[0] and f"{100 * q:.1f} ± " in md
    with pytest.raises(ValueError, match="no scene-wide threshold for lofts/2000"):
        P.add_scene_wide(res, {"apartments/1000": 5.0})


# ------------------------------------------------------------------------------ user study
class StubView:
    def __init__(self, value):
        self.value = value


class StubRenderer:
    def render(self, pose):
        return StubView(pose.x)

    def render_rgb(self, pose):
        return np.full((16, 16, 3), int(pose.x * 40) % 255, dtype=np.uint8)


class StubPanel:
    """Rater 0 prefers the higher value (tie when equal); rater 1 always answers 'a'."""

    def __len__(self):
        return 2

    def compare(self, a, b, rng, rater=None):
        if rater == 1:
            return "a"
        return "a" if a.value > b.value else "b" if a.value < b.value else "tie"


PAIRS = [(SCENE, Pose(1.0, 1.0, 0), Pose(2.0, 1.0, 0)),  # captured better -> 1
         (SCENE, Pose(1.0, 1.0, 10), Pose(3.0, 1.0, 0)),  # -> 1
         (SCENE, Pose(2.0, 1.0, 20), Pose(1.0, 1.0, 20)),  # captured worse -> 0
         (SCENE, Pose(1.0, 2.0, 0), Pose(1.0, 2.0, 90))]  # same value -> tie 0.5


def test_study_scores_sentinels_and_ttest():
    from scipy import stats

    res = preference_study(PAIRS, renderer_for=lambda k: StubRenderer(), panel=StubPanel(), n_participants=2,
                           careless_rate=0.0, seed=0)
    assert res["n_kept"] == 1 and res["n_dropped"] == 1  # rater 1 says 'left' on the sentinels
    kept = [p for p in res["participants"] if p["kept"]]
    assert kept[0]["rater"] == 0 and kept[0]["sentinel_answers"] == ["tie"] * 3
    x = np.array([1.0, 1.0, 0.0, 0.5])
    assert res["n_judgements"] == 4 and res["mean"] == pytest.approx(x.mean())
    assert res["se"] == pytest.approx(x.std(ddof=1) / 2)
    t = stats.ttest_1samp(x, 0.5)
    assert res["t"] == pytest.approx(t.statistic) and res["p"] == pytest.approx(t.pvalue)
    assert res["counts"] == {"captured": 2, "initial": 1, "tie": 1}
    # careless participants answer at random and nearly always fail the sentinels
    careless = preference_study(PAIRS, renderer_for=lambda k: StubRenderer(), panel=StubPanel(), n_participants=20,
                                careless_rate=1.0, seed=1)
    assert careless["n_careless"] == 20 and careless["n_kept"] == careless["n_careless_kept"] < 5
    # the tie-band rule: a panel with noiseless raters answers identical views 'tie'
    class Always(StubPanel):
        tie_margin = 0.25
        raters = [None, None]

        def compare(self, a, b, rng, rater=None):
            return "a"

    assert preference_study(PAIRS, lambda k: StubRenderer(), Always(), 2, careless_rate=0.0)["n_kept"] == 2
    assert preference_study(PAIRS, lambda k: StubRenderer(), Always(), 2, careless_rate=0.0,
                            sentinel_rule="compare")["n_kept"] == 0


def test_study_real_panel_smoke(world_renderer):
    from autophoto.aesthetics.rater import Panel

    recs = [{"scene": "apartments/1000", "start_pose": list(st["pose"]),
             "final_pose": list(Pose(st["pose"].x, st["pose"].y, st["pose"].yaw_deg + 90))}
            for st in P.start_states(SCENE, 3, 0)]
    pairs = pairs_from_records(recs)
    res = preference_study(pairs, renderer_for=lambda k: world_renderer(*k, 32, 32), panel=Panel(n_raters=4),
                           n_participants=4, careless_rate=0.0, seed=0)
    assert res["n_kept"] == 4 and res["n_judgements"] == 12
    # the mean and its standard error by hand, from the answers counted
    c = res["counts"]
    x = np.array([1.0] * c["captured"] + [0.5] * c["tie"] + [0.0] * c["initial"])
    assert len(x) == 12 and res["mean"] == pytest.approx(x.mean(), abs=1e-12)
    assert res["se"] == pytest.approx(x.std(ddof=1) / np.sqrt(12), abs=1e-12)
    kept = [p["mean_score"] for p in res["participants"] if p["kept"]]
    assert res["mean"] == pytest.approx(np.mean(kept), abs=1e-12)  # 3 judgements each


# ------------------------------------------------------------------------------ figures
def test_figures_return_figures():
    from matplotlib.figure import Figure

    from autophoto.viz.evaluation import episode_length_hist, initial_vs_captured, table2_bars

    res, _ = _synthetic_results()
    for fig in (table2_bars(res), episode_length_hist(res), episode_length_hist(res, methods=["random"]),
                initial_vs_captured(res["episodes"]["autophoto"], renderer_for=lambda k: StubRenderer(), k=3)):
        assert isinstance(fig, Figure)
    with pytest.raises(ValueError):
        episode_length_hist(res, methods=["nope"])
    import matplotlib.pyplot as plt

    plt.close("all")


def test_card_table2_keeps_headline_numbers():
    res, blocks = _synthetic_results()
    c = P.card_table2(res, "autophoto", "autophoto evaluate --x")
    assert c["command"] == "autophoto evaluate --x" and c["episodes_per_scene"] == 20 and c["scorer_hash"] == "x"
    assert list(c["autophoto"]) == ["apartments", "lofts", "all"]
    apt = c["autophoto"]["apartments"]
    assert set(apt) == set(P.CARD_KEYS) and apt["n"] == 20
    pooled = np.mean([r["success"] for r in res["episodes"]["autophoto"]])
    assert c["autophoto"]["all"]["n"] == 40 and c["autophoto"]["all"]["success_rate"] == pytest.approx(pooled)
    with pytest.raises(ValueError, match="no method 'keyframe'"):
        P.card_table2(res, "keyframe", "x")
    assert "env_kwargs" not in c  # the paper's environment: the card format of earlier versions
    res["config"]["env_kwargs"] = {"world": 2}  # another environment: the card says which
    assert P.card_table2(res, "autophoto", "x")["env_kwargs"] == {"world": 2}


@pytest.mark.slow
def test_study_cli_records_into_the_artifact_card(tmp_path):
    from autophoto.cli import main

    res, _ = _synthetic_results()
    for r in res["episodes"]["autophoto"]:  # a pose inside apartments/1000, and a different one captured
        r["start_pose"], r["final_pose"] = [2.0, 2.0, 0], [2.0, 2.0, 90]
    P.save_results(res, tmp_path / "res.json")
    card = tmp_path / "agent.json"
    card.write_text(json.dumps({"artifact": "agent.zip", "metrics": {"table2": {"kept": 1}}}))
    rc = main(["study", "--results", str(tmp_path / "res.json"), "--photos", "4", "--participants", "3",
               "--agent", str(tmp_path / "agent.zip"), "--record-card", "--record-nonstandard"])
    assert rc == 0
    got = json.loads(card.read_text())
    st = got["metrics"]["preference_study"]
    assert got["metrics"]["table2"] == {"kept": 1}  # merged, not replaced
    assert st["n_judgements"] > 0 and "--record-card" not in st["command"]
    from autophoto.evaluation.study import pairs_from_records, preference_study

    again = preference_study(pairs_from_records(res["episodes"]["autophoto"], 4, 0), n_participants=3, seed=0)
    assert {k: st[k] for k in ("mean", "se", "n_judgements", "n_kept")} == {
        k: again[k] for k in ("mean", "se", "n_judgements", "n_kept")}  # the study's own numbers, recorded
    assert st["command"].startswith("autophoto study --results")
    card.unlink()
    assert main(["study", "--results", str(tmp_path / "res.json"), "--photos", "4", "--participants", "3",
                 "--agent", str(tmp_path / "agent.zip"), "--record-card", "--record-nonstandard"]) == 2


def test_figures_name_both_budget_rules():
    from autophoto.viz.evaluation import _labels, table2_bars

    res, _ = _synthetic_results()
    acts = json.loads(json.dumps(res))  # as the CLI does: only the probing method is re-run
    acts["methods"] = {"greedy": acts["methods"]["greedy"]}
    acts["episodes"] = {"greedy": acts["episodes"]["greedy"]}
    acts["config"]["budget_rule"] = "actions"
    both = P.combine_budget_rules({"moves": res, "actions": acts})
    names = sorted(both["methods"], key=P.method_sort_key)
    labels = dict(zip(names, _labels(both, names)))
    assert labels["greedy"] == "Greedy (16 moves)" and labels["greedy@actions"] == "Greedy (16 actions)"
    assert labels["random"] == "Random"
    fig = table2_bars(both)
    ticks = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert "Greedy (16 moves)" in ticks and "Greedy (16 actions)" in ticks
    assert "moves or actions" in fig.axes[0].get_title()
    import matplotlib.pyplot as plt

    plt.close("all")


def test_table2_reading_is_built_from_the_results_and_skips_what_they_lack():
    from autophoto.evaluation import protocol as P

    def fam(p, n, **kw):
        return {"n": n, "success_rate": p, "success_se": (p * (1 - p) / n) ** 0.5, "median_steps": 7.0,
                "mean_probes": 0.0, **kw}

    res = {"config": {"budget_limit": 16}, "methods": {
        "autophoto": {"families": {"apartments": fam(0.87, 2000), "lofts": fam(0.8, 1800)}},
        "greedy": {"families": {"apartments": fam(0.955, 2000, mean_probes=29.4), "lofts": fam(0.938, 1800, mean_probes=31.5)}},
        "greedy@actions": {"families": {"apartments": fam(0.16, 2000), "lofts": fam(0.13, 1800)}},
        "random": {"families": {"apartments": fam(0.15, 2000), "lofts": fam(0.15, 1800)}}}}
    text = P.table2_reading(res)
    assert "87.0 % over N = 2000" in text and "= 0.0075" in text and "± 0.8" in text
    assert "median of 7 / 7 actions" in text and "29 / 32 neighbouring views" in text and "95.5 / 93.8 %" in text
    assert "16.0 / 13.0 %" in text and "Random's 15.0 / 15.0 %" in text
    only = P.table2_reading({"methods": {"random": res["methods"]["random"]}})
    assert only == ""
