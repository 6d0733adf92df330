"""The noiseless :class:`Rater` (terms -> the AVA 1..10 score) and the noisy :class:`Panel` of
simulated raters (AVA-like votes, pairwise preferences, CPC-like crop scores)."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, replace

import numpy as np

from ...errors import InputError, InputTypeError
from .terms import (
    CATEGORY_INTEREST,
    RATER_VERSION,
    TERM_NAMES,
    RaterWeights,
    compute_terms,
    crop_view,
    smoothstep,
)


# ------------------------------------------------------------------------------ rater
class Rater:
    """The noiseless simulated rater: ``Rater(weights).score(view)`` on the AVA 1..10 scale."""

    def __init__(self, weights: RaterWeights | None = None):
        self.weights = weights if weights is not None else RaterWeights()
        if not isinstance(self.weights, RaterWeights):
            raise InputTypeError(f"weights must be a RaterWeights, got {type(self.weights).__name__}")
        tw = self.weights.term_weights()
        self._names = tuple(tw)
        self._w = np.array([tw[k] for k in self._names])
        self._w = self._w / self._w.sum()

    @property
    def hash(self) -> str:
        """Stable short hex of the formulas' version, the weights and the category interests."""
        rec = {"version": RATER_VERSION, "weights": asdict(self.weights), "interest": CATEGORY_INTEREST}
        return hashlib.sha256(json.dumps(rec, sort_keys=True).encode()).hexdigest()[:12]

    def terms(self, view) -> dict[str, float]:
        """Every term (see :func:`compute_terms`)."""
        return compute_terms(view)

    def score_from_terms(self, terms: dict) -> float:
        """The score from a :meth:`terms` dict (cheap: lets many raters share one analysis)."""
        wt = self.weights
        q = wt.offset + wt.gain * float(sum(w * terms[k] for w, k in zip(self._w, self._names)))
        factor = (1 - wt.near_penalty * smoothstep(0.25, 0.8, terms["near_share"])) * (
            1 - wt.exposure_penalty * (1 - terms["exposure"]))
        return float(1 + 9 * min(max(q * factor, 0.0), 1.0))

    def score(self, view) -> float:
        """Noiseless expected score on the AVA 1..10 scale."""
        return self.score_from_terms(compute_terms(view))

    def __repr__(self) -> str:
        return f"Rater(hash={self.hash})"


class Panel:
    """A panel of simulated human raters around a base :class:`RaterWeights`.

    Rater ``r`` has term weights ``w_i * exp(weight_jitter * z_ri)`` (log-normal, z ~ N(0, 1))
    and a bias ``b_r ~ N(0, bias_sd)``; each judgement adds noise ``N(0, noise)``.

    * :meth:`votes`: AVA-like vote counts of scores 1..10 (``round(s_r + b_r + e)``, clipped);
    * :meth:`compare`: a preference between two views with ties (noise ``compare_noise`` per
      view; a tie when the noisy difference is within ``tie_margin``);
    * :meth:`crop_scores`: CPC-like integer scores 1..5 of crops,
      ``round(3 + crop_gain * (s_r + b_r - crop_centre) + e)`` with ``e ~ N(0, crop_noise)``,
      clipped to 1..5. The real CPC raw annotations use 1..5 (Wei et al. 2018); check your copy.

    With the defaults an AVA-like image's votes have a standard deviation of about 1.36
    (AVA: ~1.4) and their mean correlates 0.97-0.98 (Spearman) with the noiseless score;
    CPC-like crop means (6 annotators) have a within-image standard deviation of ~0.54 and
    pairs at least 0.5 apart agree with the noiseless order 94 % of the time.
    """

    def __init__(self, n_raters: int = 60, seed: int = 0, base: RaterWeights | None = None,
                 weight_jitter: float = 0.35, bias_sd: float = 0.4, noise: float = 1.3,
                 compare_noise: float = 0.5, tie_margin: float = 0.25, crop_gain: float = 1.5,
                 crop_centre: float = 6.0, crop_noise: float = 0.6):
        if not isinstance(n_raters, (int, np.integer)) or n_raters < 1:
            raise InputError(f"n_raters must be a positive integer, got {n_raters!r}")
        for name, v in (("weight_jitter", weight_jitter), ("bias_sd", bias_sd), ("noise", noise),
                        ("compare_noise", compare_noise), ("tie_margin", tie_margin), ("crop_gain", crop_gain),
                        ("crop_noise", crop_noise)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InputError(f"Panel {name} must be a finite number >= 0, got {v!r}")
        self.base = base if base is not None else RaterWeights()
        self.seed = int(seed)
        self.params = dict(n_raters=int(n_raters), seed=self.seed, weight_jitter=float(weight_jitter),
                           bias_sd=float(bias_sd), noise=float(noise), compare_noise=float(compare_noise),
                           tie_margin=float(tie_margin), crop_gain=float(crop_gain), crop_centre=float(crop_centre),
                           crop_noise=float(crop_noise))
        rng = np.random.default_rng([0xA7, self.seed])
        self.raters = []
        for _ in range(int(n_raters)):
            z = rng.normal(size=len(TERM_NAMES))
            jit = {t: getattr(self.base, t) * float(np.exp(weight_jitter * zi)) for t, zi in zip(TERM_NAMES, z)}
            self.raters.append(Rater(replace(self.base, **jit)))
        self.bias = rng.normal(0.0, bias_sd, int(n_raters))
        self.noise = float(noise)
        self.compare_noise, self.tie_margin = float(compare_noise), float(tie_margin)
        self.crop_gain, self.crop_centre, self.crop_noise = float(crop_gain), float(crop_centre), float(crop_noise)
        self.base_rater = Rater(self.base)
        self._wmat = None

    def __len__(self) -> int:
        return len(self.raters)

    @property
    def hash(self) -> str:
        rec = {"base": self.base_rater.hash, **self.params}
        return hashlib.sha256(json.dumps(rec, sort_keys=True).encode()).hexdigest()[:12]

    def rater_scores(self, view_or_terms) -> np.ndarray:
        """Every panel rater's noiseless score (without bias) of a view or a terms dict.

        Vectorised over raters; equal to ``[r.score_from_terms(terms) for r in self.raters]``."""
        terms = view_or_terms if isinstance(view_or_terms, dict) else compute_terms(view_or_terms)
        if self._wmat is None:
            self._wmat = np.stack([r._w for r in self.raters])  # noqa: SLF001 - Rater is this module's
            self._wnames = self.raters[0]._names  # noqa: SLF001 - Rater is this module's
        t = np.array([terms[k] for k in self._wnames])
        b = self.base
        q = b.offset + b.gain * (self._wmat @ t)
        factor = (1 - b.near_penalty * smoothstep(0.25, 0.8, terms["near_share"])) * (
            1 - b.exposure_penalty * (1 - terms["exposure"]))
        return 1 + 9 * np.clip(q * factor, 0.0, 1.0)

    def votes(self, view, n_votes: int, rng: np.random.Generator) -> np.ndarray:
        """AVA-like vote counts: int array of 10 counts for scores 1..10, summing to ``n_votes``.

        Each vote comes from a panel rater drawn uniformly (with replacement)."""
        if not isinstance(n_votes, (int, np.integer)) or n_votes < 1:
            raise InputError(f"n_votes must be a positive integer, got {n_votes!r}")
        s = self.rater_scores(view)
        who = rng.integers(0, len(self.raters), int(n_votes))
        v = np.clip(np.rint(s[who] + self.bias[who] + self.noise * rng.normal(size=int(n_votes))), 1, 10)
        return np.bincount(v.astype(np.int64) - 1, minlength=10).astype(np.int64)

    def compare(self, view_a, view_b, rng: np.random.Generator, rater: int | None = None) -> str:
        """'a', 'b' or 'tie': one rater's (random unless given) noisy judgement of a pair."""
        r = int(rng.integers(0, len(self.raters))) if rater is None else int(rater)
        if not 0 <= r < len(self.raters):
            raise InputError(f"rater must be in 0..{len(self.raters) - 1}, got {rater}")
        sa = self.raters[r].score(view_a) + self.compare_noise * rng.normal()
        sb = self.raters[r].score(view_b) + self.compare_noise * rng.normal()
        d = sa - sb
        return "a" if d > self.tie_margin else "b" if d < -self.tie_margin else "tie"

    def crop_scores(self, view, boxes, n_annotators: int, rng: np.random.Generator) -> np.ndarray:
        """CPC-like integer scores 1..5: int array (n_annotators, len(boxes)).

        The annotators are distinct panel raters (drawn without replacement while the panel
        is large enough); every annotator scores every crop ``crop_view(view, box)``."""
        return self.crop_scores_from_terms([compute_terms(crop_view(view, b)) for b in boxes], n_annotators, rng)

    def crop_scores_from_terms(self, crop_terms, n_annotators: int, rng: np.random.Generator) -> np.ndarray:
        """:meth:`crop_scores` from the crops' terms dicts (computed once by the caller)."""
        if isinstance(n_annotators, bool) or not isinstance(n_annotators, (int, np.integer)) or n_annotators < 1:
            raise InputError(f"n_annotators must be a positive integer, got {n_annotators!r}")
        who = rng.choice(len(self.raters), int(n_annotators), replace=n_annotators > len(self.raters))
        if not len(crop_terms):
            return np.zeros((int(n_annotators), 0), dtype=np.int64)
        s = np.stack([self.rater_scores(t)[who] for t in crop_terms], axis=1) + self.bias[who][:, None]
        out = 3 + self.crop_gain * (s - self.crop_centre) + self.crop_noise * rng.normal(size=s.shape)
        return np.clip(np.rint(out), 1, 5).astype(np.int64)
