"""The runtime photographers on controlled scores, the simulated study's side placement, a
capture's photographs against its recorded poses, and the study server's body limit.

* :class:`PolicyPhotographer` behind a fake agent whose action logits the test sets: ``act`` is the
  policy's choice, ``blocked`` re-decides from the SAME frame, memory and episode start as that
  ``act`` (the next best unrefused action, or a draw from the renormalised rest), never a
  refused action, CAPTURE only when every move was refused (or the policy itself ranks it next);
* :class:`RandomPhotographer` and :class:`ThirdsPhotographer` on synthetic frames (a bright square
  on a dark background: the spectral-residual blob sits on it);
* :func:`preference_study` with a panel that reports where it saw the captured photo;
* ``capture``'s ``initial.png`` / ``captured.png`` re-rendered from ``result.json``'s poses;
* :class:`~autophoto.evaluation.studyweb.app.BodyLimit` driven as an ASGI app (declared and
  streamed bodies, chunked without Content-Length).
"""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest
import torch

import autophoto  # noqa: F401
from autophoto.agents.baselines import movement_actions
from autophoto.constants import CAPTURE_ACTION
from autophoto.runtime import PolicyPhotographer, RandomPhotographer, ThirdsPhotographer, run
from autophoto.world.navigation import Pose

MOVES = movement_actions(9)


class FixedScorer:
    """score = mean pixel, features = the frame's mean per channel (enough to tell frames apart)."""

    hash = "fixed"

    def score_and_features(self, images, layers="multi"):
        im = np.asarray(images[0], dtype=np.float32)
        return np.array([im.mean()], np.float32), im.reshape(-1, 3).mean(0)[None].astype(np.float32)


class LogitPolicy:
    """``step(obs, state, episode_start) -> (logits (1, 9), state)``: the logits the test set,
    recording what it was asked with (the imitation policy's API)."""

    def __init__(self, logits):
        self.logits, self.asked = torch.tensor([logits], dtype=torch.float32), []

    def step(self, obs, state, episode_start):
        self.asked.append((obs.clone(), state, np.array(episode_start).copy()))
        return self.logits.clone(), state


class LogitAgent:
    """A batched ``act`` that takes the argmax (deterministic) or a seeded draw of LogitPolicy's
    logits; the state counts its decisions."""

    name = "logits"

    def __init__(self, logits, deterministic=True):
        self.policy, self.deterministic, self.acts = LogitPolicy(logits), deterministic, 0

    def act(self, obs, state, episode_start):
        self.acts += 1
        logits, _ = self.policy.step(torch.as_tensor(obs), state, episode_start)
        return np.array([int(logits[0].argmax())]), (0 if state is None else state) + 1


def _frame(cx=48, cy=48, n=96, s=8):
    f = np.full((n, n, 3), 40, np.uint8)
    f[cy - s // 2:cy + s // 2, cx - s // 2:cx + s // 2] = 230
    return f


# ------------------------------------------------------------------------------ PolicyPhotographer
def test_policy_photographer_acts_on_the_policy_and_blocked_takes_the_next_best():
    #          fwd  l30  r30  CAP  back l10  r10  l90  r90
    logits = [0.5, 9.0, 2.0, 2.5, 7.0, 3.0, 8.0, 0.2, 0.1]
    agent = LogitAgent(logits)
    ph = PolicyPhotographer(agent, FixedScorer())
    frame = _frame()
    assert ph.act(frame) == 1 and agent.acts == 1
    assert ph.score == pytest.approx(frame.mean())
    state_after_act = ph.state
    # refusals from this frame: the next best each time (6, then 4, then 5); the memory is untouched
    assert ph.blocked(1) == 6 and ph.blocked(6) == 4 and ph.blocked(4) == 5
    assert agent.acts == 1 and ph.state == state_after_act
    # every re-decision was asked with the last act's frame, memory (None: the first frame) and start
    for obs, state, start in agent.policy.asked[1:]:
        np.testing.assert_allclose(obs.numpy()[0], frame.reshape(-1, 3).mean(0), rtol=1e-6)
        assert state is None and start.tolist() == [True]
    # next: CAPTURE (logit 2.5 > the rest): the policy's own next choice
    assert ph.blocked(5) == CAPTURE_ACTION
    # a second frame: act sees the memory and a continued episode; blocked asks with those
    other = _frame(20, 64)
    assert ph.act(other) == 1
    assert ph.blocked(1) == 6  # the refusals of the earlier frame are forgotten
    obs, state, start = agent.policy.asked[-1]
    assert state == state_after_act and start.tolist() == [False]
    np.testing.assert_allclose(obs.numpy()[0], other.reshape(-1, 3).mean(0), rtol=1e-6)


def test_policy_photographer_blocked_never_returns_a_refused_move_and_captures_when_all_are():
    logits = [5.0, 4.0, 3.0, -9.0, 2.0, 1.0, 0.0, -1.0, -2.0]  # CAPTURE ranked last: never chosen early
    ph = PolicyPhotographer(LogitAgent(logits), FixedScorer())
    a = ph.act(_frame())
    answers = [a]
    for _ in range(9):  # bounded: a photographer that repeats a refused move must fail, not hang
        if a == CAPTURE_ACTION:
            break
        a = ph.blocked(a)
        answers.append(a)
    assert answers == [0, 1, 2, 4, 5, 6, 7, 8, CAPTURE_ACTION]  # every move in the policy's order, then CAPTURE
    with pytest.raises(ValueError, match="CAPTURE"):
        ph.blocked(CAPTURE_ACTION)
    with pytest.raises(RuntimeError, match="act"):
        PolicyPhotographer(LogitAgent(logits), FixedScorer()).blocked(0)


class _NoLogitsAgent:
    """An agent that exposes no distribution: blocked() can only ask its act again. It keeps
    proposing ``wants`` in turn, recording the memory and episode start it was asked with."""

    name = "no-logits"

    def __init__(self, wants):
        self.wants, self.asked = list(wants), []

    def act(self, obs, state, episode_start):
        self.asked.append((state, np.array(episode_start).copy()))
        a = self.wants[min(len(self.asked) - 1, len(self.wants) - 1)]
        return np.array([a]), ("memory", len(self.asked))


def test_blocked_without_a_distribution_asks_again_from_the_same_memory_and_never_captures_for_it():
    agent = _NoLogitsAgent([0, 0, 0, 2])  # act: 0; refused; asked again: 0 (refused), 0, then 2
    ph = PolicyPhotographer(agent, FixedScorer())
    assert ph.act(_frame()) == 0
    assert ph.blocked(0) == 2
    assert [st for st, _ in agent.asked] == [None] * 4 and all(s.tolist() == [True] for _, s in agent.asked)
    assert ph.state == ("memory", 1)  # the memory act left, not the re-asks'
    # an agent that insists on a refused move: after 8 re-asks, the first move not refused (not CAPTURE)
    stubborn = PolicyPhotographer(_NoLogitsAgent([0]), FixedScorer())
    stubborn.act(_frame())
    assert stubborn.blocked(0) == 1
    assert len(stubborn.agent.asked) == 1 + 8


def test_a_sampling_policy_redraws_from_the_renormalised_rest():
    # two equal moves carry the mass; refusing one leaves the other certain
    logits = [-50.0] * 9
    logits[2] = logits[7] = 10.0
    agent = LogitAgent(logits, deterministic=False)
    ph = PolicyPhotographer(agent, FixedScorer())
    draws = []
    for seed in range(40):
        ph.reset(seed=seed)
        ph.act(_frame())  # the fake act is an argmax (2); blocked draws from the policy's logits
        draws.append(ph.blocked(8))  # 8 refused: the draw is 2 or 7, about half each
        assert ph.blocked(2) == 7  # only 7 is left with mass
    assert set(draws) == {2, 7} and 10 <= draws.count(2) <= 30
    ph.reset(seed=3)
    ph.act(_frame())
    again = ph.blocked(8)
    assert again == draws[3]  # the same seed, the same draw


# ------------------------------------------------------------------------------ frame-only baselines
def test_random_photographer_moves_for_its_budget_then_captures():
    ph = RandomPhotographer(budget=5, seed=2)
    acts = [ph.act(_frame()) for _ in range(7)]
    assert all(a in MOVES for a in acts[:5]) and acts[5:] == [CAPTURE_ACTION] * 2
    ph.reset(seed=2)
    assert [ph.act(_frame()) for _ in range(5)] == acts[:5]  # seeded
    ph.reset(seed=3)
    assert [ph.act(_frame()) for _ in range(5)] != acts[:5]
    with pytest.raises(RuntimeError, match="act"):
        RandomPhotographer().blocked(0)


def test_random_photographer_blocked_redraws_a_move_never_a_refused_one():
    for seed in range(10):
        ph = RandomPhotographer(budget=16, seed=seed)
        a, refused = ph.act(_frame()), []
        for _ in range(9):
            if a == CAPTURE_ACTION:
                break
            refused.append(a)
            a = ph.blocked(a)
            assert a not in refused
        assert sorted(refused) == MOVES  # CAPTURE only once every move of this frame was refused
        # the next frame starts with nothing refused
        assert ph.act(_frame()) in MOVES or ph.moves >= 16


def test_thirds_photographer_decides_from_the_blob_and_blocked_redecides_from_the_same_frame():
    on_third = _frame(32, 64)  # the blob at (0.35, 0.64): on the lower-left third
    left_of = _frame(20, 64)  # left of the left third column: turn left 10 (the scene moves right)
    centred = _frame(48, 48)  # right of the left column (u 0.49): turn right 10
    high = _frame(32, 52)  # on the column, between the horizon and the third: forward
    assert ThirdsPhotographer(seed=0).act(on_third) == CAPTURE_ACTION
    assert ThirdsPhotographer(seed=0).act(left_of) == 5
    assert ThirdsPhotographer(seed=0).act(centred) == 6
    ph = ThirdsPhotographer(seed=0)
    assert ph.act(high) == 0
    explore = 7 if ph.explore_left else 8
    assert ph.blocked(0) == explore  # the wanted step refused: the exploring turn
    assert ph.blocked(explore) == 1  # that refused too: the first move not refused
    assert ph.blocked(1) == 2
    # the same frame after a translation: the step collided, avoided from this view
    ph = ThirdsPhotographer(seed=0)
    assert ph.act(high) == 0
    assert ph.act(high) == (7 if ph.explore_left else 8)
    # the budget: refused tries stay charged, CAPTURE when it is spent
    ph = ThirdsPhotographer(budget=2, seed=0)
    assert ph.act(left_of) == 5 and ph.blocked(5) != CAPTURE_ACTION and ph.act(left_of) == CAPTURE_ACTION


class _RefusingBody:
    def __init__(self, refuse=(0,)):
        self.refuse, self.moves = set(refuse), []

    def frame(self):
        return _frame(32, 52)

    def move(self, a):
        self.moves.append(int(a))
        return int(a) in self.refuse


def test_run_with_blocked_asks_the_photographer_again_on_a_refusal_and_never_captures_for_it():
    body = _RefusingBody()
    ep = run(ThirdsPhotographer(budget=6, seed=0), body, on_collision="blocked")
    assert ep.actions[0] == 0 and ep.collisions[0] is True and ep.requeries == ep.n_collisions
    assert ep.actions[1] in (7, 8)  # re-decided from the same frame, not CAPTURE
    assert ep.actions[-1] == CAPTURE_ACTION and not ep.forced


# ------------------------------------------------------------------------------ the study's sides
class _Tag:
    def __init__(self, pose):
        self.pose = pose


class _Renderer:
    def render(self, pose):
        return _Tag(pose)


class _SidePanel:
    """Answers 'a' (left) always, and records whether the captured view was on the left."""

    def __init__(self, captured):
        self.captured, self.seen = captured, []

    def compare(self, left, right, rng, rater=None):
        if left is right:
            return "tie"  # a sentinel
        self.seen.append((left.pose in self.captured, right.pose in self.captured))
        return "a"


def _pairs(n=12):
    return [(("apartments", 1000), Pose(0.25 * i, 0, 0), Pose(0.25 * i, 1, 90)) for i in range(n)]


def test_the_study_places_the_captured_photo_on_a_random_side_and_scores_by_side():
    pairs = _pairs()
    captured = {p[2] for p in pairs}
    panel = _SidePanel(captured)
    res = _study(pairs, panel, seed=0)
    assert res["n_kept"] == 20 and res["n_judgements"] == 20 * 12 == len(panel.seen)
    assert all(a != b for a, b in panel.seen)  # one side each
    left = sum(a for a, _ in panel.seen)
    assert 0.4 <= left / len(panel.seen) <= 0.6  # balanced
    # 'left' preferred: a judgement scores 1 exactly when the captured photo was on the left
    assert res["mean"] == pytest.approx(left / len(panel.seen), abs=1e-12)
    assert res["counts"] == {"captured": left, "initial": len(panel.seen) - left, "tie": 0}
    again = _SidePanel(captured)
    _study(pairs, again, seed=0)
    assert again.seen == panel.seen  # the placement is the seed's
    other = _SidePanel(captured)
    _study(pairs, other, seed=1)
    assert other.seen != panel.seen


def test_a_rater_preferring_the_captured_photo_scores_one_on_either_side():
    pairs = _pairs(6)
    captured = {p[2] for p in pairs}

    class Prefers(_SidePanel):
        def compare(self, left, right, rng, rater=None):
            if left is right:
                return "tie"
            self.seen.append(left.pose in captured)
            return "a" if left.pose in captured else "b"

    panel = Prefers(captured)
    res = _study(pairs, panel, seed=4)
    assert res["mean"] == 1.0 and 0 < sum(panel.seen) < len(panel.seen)  # both sides occurred


def _study(pairs, panel, seed):
    from autophoto.evaluation.study import preference_study

    return preference_study(pairs, renderer_for=lambda key: _Renderer(), panel=panel, n_participants=20, seed=seed,
                            careless_rate=0.0)


# ------------------------------------------------------------------------------ capture's photographs
class _ScriptedAgent:
    """Left 10 twice, forward, CAPTURE."""

    name = "scripted"

    def act(self, obs, state, episode_start):
        k = 0 if episode_start[0] else state + 1
        return np.array([[5, 5, 0, 3][min(k, 3)]]), k


def test_capture_photographs_are_renders_of_the_first_and_final_poses(scorer, tmp_path):
    import cv2

    from autophoto.evaluation.capture import capture
    from autophoto.world.render import Renderer
    from autophoto.world.scenes import make_scene

    key = ("apartments", 1000)
    res = capture(*key, out=tmp_path / "cap", agent=_ScriptedAgent(), scorer=scorer, bank_cache=tmp_path / "b",
                  bank_size=12, size=16, photo_size=40)
    saved = json.loads((tmp_path / "cap" / "result.json").read_text())
    first, last = Pose(*saved["start"]), Pose(*saved["captured"])
    assert saved["trajectory"][0]["pose"] == saved["start"] and saved["trajectory"][-1]["pose"] == saved["captured"]
    assert first != last and res["captured"] == saved["captured"]
    with Renderer(make_scene(*key), 40, 40) as r:
        want_initial, want_captured = r.render_rgb(first), r.render_rgb(last)
    got_initial = cv2.imread(str(tmp_path / "cap" / "initial.png"))[..., ::-1]
    got_captured = cv2.imread(str(tmp_path / "cap" / "captured.png"))[..., ::-1]
    np.testing.assert_array_equal(got_initial, want_initial)
    np.testing.assert_array_equal(got_captured, want_captured)
    assert not np.array_equal(got_initial, got_captured)


# ------------------------------------------------------------------------------ the body limit
def _call(app, headers, chunks):
    """Drive ``app`` with one http request: ``chunks`` streamed as ``http.request`` messages."""
    sent, msgs = [], [{"type": "http.request", "body": c, "more_body": i < len(chunks) - 1}
                      for i, c in enumerate(chunks)]
    received = []

    async def receive():
        received.append(1)
        return msgs.pop(0) if msgs else {"type": "http.disconnect"}

    async def send(m):
        sent.append(m)

    scope = {"type": "http", "method": "POST", "path": "/api/x", "headers": headers}
    asyncio.run(app(scope, receive, send))
    status = next((m["status"] for m in sent if m["type"] == "http.response.start"), None)
    return status, len(received)


class _Echo:
    """The inner app: reads the whole body, answers 200, records it."""

    def __init__(self):
        self.bodies = []

    async def __call__(self, scope, receive, send):
        body, more = b"", True
        while more:
            m = await receive()
            body += m.get("body", b"")
            more = m.get("more_body", False)
        self.bodies.append(body)
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})


def test_body_limit_refuses_declared_and_streamed_bodies_over_the_limit():
    from autophoto.evaluation.studyweb.app import MAX_BODY_BYTES, BodyLimit

    inner = _Echo()
    app = BodyLimit(inner, 10)
    cl = b"content-length"
    # exactly at the limit: passes, in one piece or streamed (chunked: no Content-Length)
    assert _call(app, [(cl, b"10")], [b"0123456789"])[0] == 200
    assert _call(app, [(b"transfer-encoding", b"chunked")], [b"0123", b"4567", b"89"])[0] == 200
    assert inner.bodies == [b"0123456789"] * 2  # the inner app reads the body it was sent
    # one byte over: refused, before the app sees anything
    assert _call(app, [(cl, b"11")], [b"01234567890"]) == (413, 0)  # declared: not even read
    assert _call(app, [(b"transfer-encoding", b"chunked")], [b"012345", b"67890"]) == (413, 2)
    assert _call(app, [], [b"0" * 4, b"0" * 4, b"0" * 3, b"0" * 100]) == (413, 3)  # stops at the chunk over
    assert _call(app, [(cl, b"3")], [b"0123456789" + b"x"]) == (413, 1)  # a body longer than declared
    assert _call(app, [(cl, b"banana")], [b"x"]) == (413, 0)
    assert len(inner.bodies) == 2
    assert MAX_BODY_BYTES == 4096 and BodyLimit(inner).max_bytes == MAX_BODY_BYTES
    big = BodyLimit(inner)
    assert _call(big, [], [b"a" * 2048, b"b" * 2048])[0] == 200
    assert _call(big, [], [b"a" * 2048, b"b" * 2049])[0] == 413
