"""The fast decision path: the aesthetic model folded and frozen, the policy without SB3's wrappers.

``fast_features(model, layers)`` returns a callable ``x (1, 3, S, S) -> (score (1,), features (1, F))``
that computes what ``model.score_and_features(x, layers)`` computes, with every BatchNorm
folded into the convolution before it (``torch.nn.utils.fusion.fuse_conv_bn_eval``: exact in
real arithmetic, a few float32 ulps apart in practice) and, with ``freeze=True``, traced and
frozen by TorchScript (``torch.jit.freeze``), which removes the Python module overhead of
about 60 small modules. What each variant costs is measured by ``autophoto bench decide``
(:func:`autophoto.bench.bench_decide`); the tests check that the actions it leads to are the
reference path's on a set of frames and its scores within :data:`SCORE_ATOL`.

``sb3_step(policy, obs, state, episode_start)`` is one decision of an sb3-contrib recurrent
policy through the same modules ``predict`` runs (features extractor, actor LSTM, actor MLP,
action net) without its numpy round trips and distribution objects, and ``sample`` draws from
the logits as ``torch.distributions.Categorical`` does (the same RNG draw): bitwise the
reference's logits and actions (tested).

Tried and not kept (``autophoto bench decide``, one thread, our 2-core CPU): NCHW instead of
channels_last (slower), ``torch.jit.optimize_for_inference`` (no faster than freeze), forcing
oneDNN for the small late-stage convolutions (no faster: they are bound by reading the
weights), ``torch.compile`` (89 s to compile, no faster at batch 1).
"""

from __future__ import annotations

import copy
import warnings

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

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


def fast_features(model: nn.Module, layers: str = "multi", size: int = 128, channels_last: bool = True,
                  freeze: bool = True):
    """``x -> (scores, features)`` of ``model``, BatchNorm folded, optionally traced and frozen
    at input ``(1, 3, size, size)`` (see the module docstring)."""
    m = _ScoreAndFeatures(fold_batchnorm(model), layers).eval()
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


def sample(logits: torch.Tensor, deterministic: bool, generator=None) -> torch.Tensor:
    """Actions (N,) from logits (N, A) as SB3's categorical distribution draws them: the mode
    (argmax of the probabilities) or one ``torch.multinomial`` draw (the global RNG unless
    ``generator``)."""
    probs = torch.softmax(logits - logits.logsumexp(-1, keepdim=True), -1)
    if deterministic:
        return probs.argmax(-1)
    return torch.multinomial(probs, 1, True, generator=generator)[:, 0]
