"""The fast decision path: the aesthetic model folded and frozen, the policy without SB3's wrappers.

``fast_features(model, layers, size, backend=...)`` returns a callable ``x (1, 3, S, S) -> (score
(1,), features (1, F))`` that computes what ``model.score_and_features(x, layers)`` computes,
with every BatchNorm folded into the convolution before it
(``torch.nn.utils.fusion.fuse_conv_bn_eval``: exact in real arithmetic, a few float32 ulps
apart in practice), run by one of two backends:

* ``"torchscript"`` (the default): traced and frozen by TorchScript (``torch.jit.freeze``),
  which removes the Python module overhead of about 60 small modules;
* ``"onnx"``: exported by ``torch.onnx.export`` (the TorchScript-based exporter) from the
  loaded weights into memory and run by an ONNX Runtime session (:class:`OnnxFeatures`:
  graph optimisation level ALL, one intra-op thread per torch thread). The graph is derived
  from the weights in this process each time (about 1 s); no ``.onnx`` file is written or
  read. It needs the optional ``onnx`` extra (``onnxruntime`` and ``onnx``); without it
  asking for ``"onnx"`` warns and runs the TorchScript backend (:func:`resolve_backend`).

What each variant costs is measured by ``autophoto bench decide``
(:func:`autophoto.bench.bench_decide`); the tests check that the actions they lead to are the
reference path's on a set of frames and over episodes, and their scores and features within
:data:`SCORE_ATOL`. Measured there (one thread, our 2-core CPU loaded by a training job, 3
runs, median ms per decision): today's step path 12.7-13.2, the TorchScript fast path
10.4-11.0 (1.20-1.22x), the ONNX Runtime fast path 8.4-8.6 (1.50-1.54x), identical actions on
both. In that decision the CNN in ONNX Runtime is 5.1-5.4 ms, the LSTM step and the draw
0.8 ms, the preprocessing 0.2 ms.

``sb3_step(policy, obs, state, episode_start)`` is one decision of an sb3-contrib recurrent
policy through the same modules ``predict`` runs (features extractor, actor LSTM, actor MLP,
action net) without its numpy round trips and distribution objects, and ``sample`` draws from
the logits as ``torch.distributions.Categorical`` does (the same RNG draw): bitwise the
reference's logits and actions (tested).

Tried and not kept (``autophoto bench decide`` or the same interleaved timing, one thread, our
2-core CPU): NCHW instead of channels_last for TorchScript (slower), ``torch.jit.optimize_for_inference``
(no faster than freeze), forcing oneDNN for the small late-stage convolutions (no faster: they
are bound by reading the weights), ``torch.compile`` (89 s to compile, no faster at batch 1);
for ONNX Runtime: the dynamo exporter (``dynamo=True``: 8 s to export against 1 s, the same
session speed, 5.50 vs 5.52 ms fastest CNN call), optimisation level EXTENDED instead of ALL
(7.3 vs 5.5 ms: ALL adds the NCHWc convolution layout), exporting the unfolded model (5.7 vs
5.5 ms: ONNX Runtime folds the BatchNorms itself, no better than we do).
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from ..errors import InputError

SCORE_ATOL = 1e-4  # fast vs reference scores and features (float32; measured ~1e-6 on the shipped model)


def fold_batchnorm(model: nn.Module) -> nn.Module:
    """A copy of ``model`` (eval mode) in which every ``Conv2d`` directly followed by a
    ``BatchNorm2d`` (as attributes ``convN`` / ``bnN`` of a block, or neighbours in a
    ``Sequential``) is replaced by one convolution with a bias, and the BatchNorm by identity."""
    m = copy.deepcopy(model).eval()
    for mod in list(m.modules()):
        if isinstance(mod, nn.Sequential):
            items = list(mod.named_children())
            for (k1, a), (k2, b) in zip(items, items[1:]):
                if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d):
                    setattr(mod, k1, fuse_conv_bn_eval(a, b))
                    setattr(mod, k2, nn.Identity())
        for i in (1, 2, 3):
            conv, bn = getattr(mod, f"conv{i}", None), getattr(mod, f"bn{i}", None)
            if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
                setattr(mod, f"conv{i}", fuse_conv_bn_eval(conv, bn))
                setattr(mod, f"bn{i}", nn.Identity())
    return m


class _ScoreAndFeatures(nn.Module):
    def __init__(self, model: nn.Module, layers: str):
        super().__init__()
        self.model, self.layers = model, layers

    def forward(self, x):
        return self.model.score_and_features(x, self.layers)


BACKENDS = ("torchscript", "onnx")
ONNX_OPSET = 17


def onnx_missing() -> str | None:
    """Why the ``onnx`` backend cannot run here (the missing distribution), or None when it can:
    it needs ``onnxruntime`` to run the graph and ``onnx`` for torch's exporter
    (``pip install 'autophoto[onnx]'``)."""
    for name in ("onnxruntime", "onnx"):
        try:
            __import__(name)
        except ImportError as e:
            return f"{name} is not installed ({e})"
    return None


def resolve_backend(backend: str) -> str:
    """The backend that will run for ``backend``: itself, or ``torchscript`` with a warning when
    ``onnx`` was asked for and :func:`onnx_missing` says why it cannot run."""
    if backend not in BACKENDS:
        raise InputError(f"unknown fast-path backend {backend!r}; valid values: {', '.join(map(repr, BACKENDS))}")
    if backend == "onnx" and (why := onnx_missing()) is not None:
        warnings.warn(f"backend='onnx' asked for, but {why}: the fast path falls back to the frozen "
                      "TorchScript CNN (same actions, a little slower); pip install 'autophoto[onnx]' for it",
                      RuntimeWarning, stacklevel=2)
        return "torchscript"
    return backend


def _onnx_bytes(m: nn.Module, x: torch.Tensor) -> bytes:
    """The ONNX graph of ``m`` at input ``x``, in memory (torch's TorchScript-based exporter,
    ``dynamo=False``: 1 s here against 8 s for the dynamo exporter, the same graph speed)."""
    import io

    buf = io.BytesIO()
    with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", torch.jit.TracerWarning)  # the input-shape check: fixed shape
        # the reflect pads' index arithmetic: ONNX Runtime folds it at session creation instead
        warnings.filterwarnings("ignore", message="Constant folding - Only steps=1", category=UserWarning)
        # torch 2.13 marks the TorchScript-based exporter deprecated (as it does TorchScript)
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(m, (x,), buf, dynamo=False, input_names=["x"], output_names=["score", "features"],
                          opset_version=ONNX_OPSET, do_constant_folding=True)
    return buf.getvalue()


class OnnxFeatures:
    """``x (1, 3, S, S) float32 -> (score (1,), features (1, F))`` (torch tensors, like the
    frozen module) by an ONNX Runtime session on the CPU: graph optimisation level ALL (its
    NCHWc convolutions), ``threads`` intra-op threads, sequential. The graph is exported here
    from the loaded weights and lives in memory only (nothing read from or written to disk)."""

    def __init__(self, model: nn.Module, size: int, threads: int):
        import onnxruntime as ort

        self.size, self.threads = int(size), int(threads)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads, opts.inter_op_num_threads = self.threads, 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        graph = _onnx_bytes(model, torch.zeros(1, 3, self.size, self.size))
        self.session = ort.InferenceSession(graph, opts, providers=["CPUExecutionProvider"])
        self._check(model)

    def _check(self, model: nn.Module):
        """The session computes what the torch module does (one seeded input), or a RuntimeError."""
        x = torch.randn(1, 3, self.size, self.size, generator=torch.Generator().manual_seed(0))
        with torch.inference_mode():
            want = model(x)
        got = self(x)
        err = max(float((a - b).abs().max()) for a, b in zip(got, want))
        if not err <= SCORE_ATOL:
            raise RuntimeError(f"the ONNX Runtime graph differs from the torch model by {err:.3g} > {SCORE_ATOL}")

    def __call__(self, x):
        x = np.ascontiguousarray(x.numpy() if isinstance(x, torch.Tensor) else x, dtype=np.float32)
        score, feats = self.session.run(None, {"x": x})
        return torch.from_numpy(score), torch.from_numpy(feats)


def fast_features(model: nn.Module, layers: str = "multi", size: int = 128, channels_last: bool = True,
                  freeze: bool = True, backend: str = "torchscript", threads: int | None = None):
    """``x -> (scores, features)`` of ``model``, BatchNorm folded, at input ``(1, 3, size, size)``
    (see the module docstring). ``backend``: ``"torchscript"`` (traced and frozen when
    ``freeze``, ``channels_last`` inputs) or ``"onnx"`` (an :class:`OnnxFeatures` session on
    ``threads`` intra-op threads, default ``torch.get_num_threads()``; contiguous NCHW inputs;
    falls back to TorchScript with a warning when onnxruntime is missing, see
    :func:`resolve_backend`)."""
    m = _ScoreAndFeatures(fold_batchnorm(model), layers).eval()
    if resolve_backend(backend) == "onnx":
        return OnnxFeatures(m, size, torch.get_num_threads() if threads is None else threads)
    fmt = torch.channels_last if channels_last else torch.contiguous_format
    m = m.to(memory_format=fmt)
    if not freeze:
        return m
    x = torch.zeros(1, 3, size, size).contiguous(memory_format=fmt)
    with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
        # the model's input-shape check becomes a constant of the trace: fine, the shape is fixed
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        # torch 2.13 marks TorchScript deprecated; it still is what runs a frozen graph at batch 1
        # without a compile step (torch.compile took 89 s here and was no faster)
        warnings.simplefilter("ignore", DeprecationWarning)
        traced = torch.jit.trace(m, x, check_trace=False)
        return torch.jit.freeze(traced.eval())


def sb3_step(policy, obs: torch.Tensor, state, episode_start: bool):
    """``(logits (1, n_actions), (h, c))`` of one observation ``obs`` (1, D) of an sb3-contrib
    ``RecurrentActorCriticPolicy`` with a shared actor LSTM; ``state`` None or (h, c) tensors
    (1, 1, H); ``episode_start`` clears the state first (as ``predict`` does)."""
    if state is None or episode_start:
        z = torch.zeros(policy.lstm_hidden_state_shape)
        state = (z, z)
    feats = policy.pi_features_extractor(obs.float())
    out, state = policy.lstm_actor(feats[None], state)
    return policy.action_net(policy.mlp_extractor.forward_actor(out[0])), state


def sb3_heads(policy, obs: torch.Tensor, state, episode_start: bool):
    """``(logits (1, n_actions), value (1,), (h, c))``: :func:`sb3_step` and the critic's value of
    the same observation from the same memory, as ``policy.predict_values`` computes it with a
    shared actor LSTM (the LSTM output, through the critic's MLP and value head)."""
    if state is None or episode_start:
        z = torch.zeros(policy.lstm_hidden_state_shape)
        state = (z, z)
    feats = policy.pi_features_extractor(obs.float())
    out, new_state = policy.lstm_actor(feats[None], state)
    if policy.vf_features_extractor is not policy.pi_features_extractor:
        out_v, _ = policy.lstm_actor(policy.vf_features_extractor(obs.float())[None], state)
    else:
        out_v = out
    logits = policy.action_net(policy.mlp_extractor.forward_actor(out[0]))
    value = policy.value_net(policy.mlp_extractor.forward_critic(out_v[0]))[:, 0]
    return logits, value, new_state


def sample(logits: torch.Tensor, deterministic: bool, generator=None) -> torch.Tensor:
    """Actions (N,) from logits (N, A) as SB3's categorical distribution draws them: the mode
    (argmax of the probabilities) or one ``torch.multinomial`` draw (the global RNG unless
    ``generator``)."""
    probs = torch.softmax(logits - logits.logsumexp(-1, keepdim=True), -1)
    if deterministic:
        return probs.argmax(-1)
    return torch.multinomial(probs, 1, True, generator=generator)[:, 0]
