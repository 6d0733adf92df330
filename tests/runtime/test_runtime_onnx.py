"""The runtime's ONNX Runtime backend (``PolicyPhotographer(fast=True, backend="onnx")``): scores and
features within SCORE_ATOL of the reference on frames, the reference's actions over episodes on
frames and on the MuJoCo body, one intra-op thread at batch 1, the graph kept in memory (no
file written), and the fallback to TorchScript, with a warning only when onnx was asked for,
where onnxruntime cannot be imported. Nothing here is timed (``autophoto bench decide`` is)."""

from __future__ import annotations

import importlib.util
import sys
import tempfile
import warnings

import numpy as np
import pytest
import torch

from autophoto.runtime import MujocoBody, PolicyPhotographer, run
from autophoto.runtime.fast import SCORE_ATOL, fast_features, onnx_missing

KEY = ("apartments", 1000)
SIZE = 48  # tiny frames: the scorer resizes them to its 128 px input, in every path alike

# found, not imported, at collection (importing onnx takes a second); the tests import it
_ONNX_DISTS = [n for n in ("onnxruntime", "onnx") if importlib.util.find_spec(n) is None]
needs_onnx = pytest.mark.skipif(bool(_ONNX_DISTS), reason=f"onnx backend unavailable: {_ONNX_DISTS} not installed")


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """Batch 1 on one thread, as the runtime decides (and fast on a loaded 2-core machine, where
    two torch threads spin against each other)."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.fixture(scope="module")
def scene():
    from autophoto.world.scenes import make_scene

    return make_scene(*KEY)


@pytest.fixture(scope="module")
def scorer(shipped_scorer):
    return shipped_scorer


@pytest.fixture(scope="module")
def frames():
    from conftest import render_frames

    return render_frames(KEY, SIZE, 5)


@pytest.fixture(scope="module")
def onnx_ppo(agent, scorer):
    if onnx_missing() is not None:
        pytest.skip(f"onnx backend unavailable: {onnx_missing()}")
    return PolicyPhotographer(agent, scorer, fast=True, backend="onnx")


@pytest.mark.slow
@needs_onnx
def test_onnx_scores_and_features_match_the_reference(agent, scorer, frames, onnx_ppo):
    assert onnx_ppo.backend == "onnx"
    ref = PolicyPhotographer(agent, scorer)
    for f in frames:
        s_ref, f_ref = ref.observe(f)
        s_onnx, f_onnx = onnx_ppo.observe(f)
        assert f_onnx.shape == f_ref.shape and f_onnx.dtype == np.float32
        assert abs(s_onnx - s_ref) <= SCORE_ATOL
        assert np.abs(f_onnx - f_ref).max() <= SCORE_ATOL
    # the same numbers as the scorer's batched eager path (what the env observes)
    s_env, f_env = scorer.score_and_features(frames, layers="multi")
    got = [onnx_ppo.observe(f) for f in frames]
    assert np.abs(np.array([s for s, _ in got]) - s_env).max() <= SCORE_ATOL
    assert np.abs(np.stack([f for _, f in got]) - f_env).max() <= SCORE_ATOL


@pytest.mark.slow
@needs_onnx
def test_onnx_gives_the_reference_actions_over_episodes(agent, imitation, scorer, frames, onnx_ppo):
    for ag, onnx in ((agent, onnx_ppo), (imitation, PolicyPhotographer(imitation, scorer, fast=True, backend="onnx"))):
        ref = PolicyPhotographer(ag, scorer)
        for seed in range(3):  # one episode after the other: both sample from the agent's one RNG
            ref.reset(seed=seed)
            want = [(ref.act(f), ref.score) for f in frames]
            onnx.reset(seed=seed)
            got = [(onnx.act(f), onnx.score) for f in frames]
            assert [a for a, _ in got] == [a for a, _ in want]
            assert max(abs(s - t) for (_, s), (_, t) in zip(got, want)) <= SCORE_ATOL


@pytest.mark.slow
@needs_onnx
def test_onnx_episodes_on_the_mujoco_body_are_the_reference(agent, scorer, scene, onnx_ppo):
    from autophoto.evaluation.protocol import start_states

    pose = start_states(KEY, 1, seed=0)[0]["pose"]
    ref = PolicyPhotographer(agent, scorer)
    for seed in (0, 7):
        episodes = []
        for ph in (ref, onnx_ppo):
            with MujocoBody(scene, pose=pose, size=SIZE) as body:
                episodes.append(run(ph, body, max_actions=8, seed=seed))
        want, got = episodes
        assert got.actions == want.actions and got.collisions == want.collisions and got.forced == want.forced


@pytest.mark.slow
@needs_onnx
def test_onnx_session_threads_and_optimisation(scorer):
    import onnxruntime as ort

    for threads in (1, 2):
        f = fast_features(scorer.model, "multi", scorer.preset.input_size, backend="onnx", threads=threads)
        opts = f.session.get_session_options()
        assert opts.intra_op_num_threads == threads and opts.inter_op_num_threads == 1
        assert opts.graph_optimization_level == ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    old = torch.get_num_threads()
    try:
        torch.set_num_threads(2)  # the default: torch's thread count at construction
        assert fast_features(scorer.model, backend="onnx").session.get_session_options().intra_op_num_threads == 2
    finally:
        torch.set_num_threads(old)
    f = fast_features(scorer.model, "multi", scorer.preset.input_size, backend="onnx")
    assert f.session.get_session_options().intra_op_num_threads == 1
    x = torch.randn(1, 3, scorer.preset.input_size, scorer.preset.input_size, generator=torch.Generator().manual_seed(1))
    s, feats = f(x)
    with torch.inference_mode():
        s_ref, f_ref = scorer.model.score_and_features(x, "multi")
    assert isinstance(s, torch.Tensor) and s.shape == (1,) and feats.shape == f_ref.shape
    assert (s - s_ref).abs().max() <= SCORE_ATOL and (feats - f_ref).abs().max() <= SCORE_ATOL


@pytest.mark.slow
@needs_onnx
def test_onnx_build_leaves_no_file_behind(agent, scorer, frames, tmp_path, monkeypatch):
    # importing onnxruntime itself drops `.ses` and `mat-debug-<pid>.log` into $TMPDIR (onnxruntime 1.30
    # on Linux): import it first, so the check is about our export alone
    import onnx  # noqa: F401
    import onnxruntime  # noqa: F401

    cwd, tmp = tmp_path / "cwd", tmp_path / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    ph = PolicyPhotographer(agent, scorer, fast=True, backend="onnx")
    ph.act(frames[0])
    assert ph.backend == "onnx"
    assert list(cwd.iterdir()) == [] and list(tmp.iterdir()) == []


@pytest.mark.slow
def test_missing_onnxruntime_falls_back_to_torchscript_with_a_message(agent, scorer, frames, monkeypatch):
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # `import onnxruntime` raises ImportError
    assert "onnxruntime is not installed" in onnx_missing()
    with pytest.warns(RuntimeWarning, match=r"backend='onnx' asked for, but onnxruntime is not installed.*"
                                            r"TorchScript.*autophoto\[onnx\]"):
        ph = PolicyPhotographer(agent, scorer, fast=True, backend="onnx")
    assert ph.backend == "torchscript"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # not asked for onnx: no message
        ts = PolicyPhotographer(agent, scorer, fast=True)
        ref = PolicyPhotographer(agent, scorer)
    assert ts.backend == "torchscript" and ref.backend is None
    for seed in (0, 1):
        ref.reset(seed=seed)
        want = [ref.act(f) for f in frames]
        ph.reset(seed=seed)
        assert [ph.act(f) for f in frames] == want


def test_backend_is_checked(agent, scorer):
    with pytest.raises(ValueError, match="unknown backend 'tensorrt'"):
        PolicyPhotographer(agent, scorer, fast=True, backend="tensorrt")
    with pytest.raises(ValueError, match="pass fast=True"):
        PolicyPhotographer(agent, scorer, backend="onnx")
    with pytest.raises(ValueError, match="unknown fast-path backend"):
        fast_features(scorer.model, backend="openvino")


def _decide_result(**kw):
    res = {"scene": "apartments/1", "size": 128, "threads": 1, "frames": 16, "render_ms": (2.9, 2.5),
           "step_path_ms": (8.0, 7.5), "runtime_ms": (8.0, 7.6), "runtime_fast_ms": (6.4, 6.0),
           "speedup": 1.25, "identical_actions": True, "onnx_missing": None}
    return {**res, **kw}


def test_format_decide_reports_the_onnx_row_and_its_actions():
    from autophoto.bench import format_decide

    out = format_decide(_decide_result(runtime_onnx_ms=(4.0, 3.8), speedup_onnx=2.0, identical_actions_onnx=True))
    assert "| runtime, fast, onnx (folded CNN in ONNX Runtime, lean LSTM step) | 4.00 | 3.80 | 2.00x |" in out
    assert out.endswith("decide: 6.40 ms (torchscript), 4.00 ms (onnx) vs today's 8.00 ms: 1.25x, 2.00x; "
                        "identical actions on these frames: yes")
    out = format_decide(_decide_result(runtime_onnx_ms=(4.0, 3.8), speedup_onnx=2.0, identical_actions_onnx=False))
    assert "identical actions on these frames: NO" in out and "torchscript yes, onnx NO" in out
    out = format_decide(_decide_result(onnx_missing="onnxruntime is not installed (x)"))
    assert "onnx backend not measured: onnxruntime is not installed (x)" in out and "(onnx)" not in out
    assert out.endswith("vs today's 8.00 ms: 1.25x; identical actions on these frames: yes")
