"""A transparent simulated rater: the stand-in for the AVA and CPC human raters.

Human judgements are not available offline, so every "human" score in this project comes
from :class:`Rater`, a hand-written function of what a view shows. It reads the renderer's
privileged depth and segmentation maps (never available to the learned model, which must
imitate it from pixels) and rewards COMPOSITION, not only the presence of furniture:

======================  ===============================================================
term                    what it measures (formulas in each function's docstring)
======================  ===============================================================
``subject_area``        share of the frame on furniture/decor, preferring a middle range
``rule_of_thirds``      subjects' centroids near the third intersections (Liu et al. 2010)
``visual_balance``      centre of visual mass near the frame centre (Liu et al. 2010)
``truncation``          subjects not cut by the frame edge (big, salient objects count most)
``main_subject``        one clearly dominant subject of a useful size
``clutter``             a moderate number of distinct visible subjects (about 4)
``depth_layering``      foreground / middle / background layers (entropy of depth bins)
``clearance``           no wall or obstacle within ~0.8 m
``openness``            a deep view (through a doorway, along a room), 90th depth percentile
``exposure``            mean luminance in range, highlights used, few clipped pixels
``colourfulness``       Hasler and Suesstrunk (2003), soft-saturated
======================  ===============================================================

Every term is a float in [0, 1], computed from shares and normalised coordinates, so it
works at any resolution and on crops (:func:`crop_view`). The score is

    q      = offset + gain * sum_i(w_i t_i) / sum_i(w_i)
    factor = (1 - near_penalty * smoothstep(0.25, 0.8, near_share))
             * (1 - exposure_penalty * (1 - t_exposure))
    score  = 1 + 9 * clip(q * factor, 0, 1)                  (the AVA 1..10 scale)

The multiplicative factor is the "egregious fault" penalty: a wall close-up or a badly
exposed frame (gain x4 or x0.5) loses most of its score whatever else it shows.

:class:`Panel` turns the noiseless score into noisy judgements: raters whose weights are
drawn log-normally around the base weights, a per-rater bias and noise per judgement;
AVA-like vote histograms, pairwise preferences with ties, and CPC-like integer crop scores.

:func:`pixel_statistics` and :class:`PixelBaseline` are the control: a quadratic ridge
regression on global pixel statistics. :func:`calibration_report` measures how much of the
rater such a baseline explains (it should explain clearly less on views with furniture than
overall: most of the easy signal is "is there furniture in view").

Calibration (``calibration_report`` on apartments/train 0-9, 1500 random views at 128 px,
seed 0, rater hash cf87187a632b): scores 6.07 +- 0.93 (min 2.0, p5 4.0, p50 6.36, p95 7.04,
max 7.48), left-skewed (-1.6: a tail of wall and furniture close-ups); scene means
5.80-6.30, scene std 0.80-1.09 (mean 0.92; the paper's Gibson scenes: 0.6-0.9); 6.1 % of a
scene's views lie above its mean + std (the paper: ~13 % beat tau). 6.6 % of views are bare
walls (furniture share < 1 %, score 4.17); 58 % are furnished (share >= 0.15, 6.24 +- 0.82).
The pixel baseline (fit on 750 views, tested on the other 750): Spearman 0.74 overall, 0.63
on furnished views; 68.4 % pair accuracy on within-scene furnished pairs 0.3-1.0 apart
(73.0 % on all views). A small CNN (4 stride-2 stages, global average pool, MSE on the
score, horizontal flips) trained 5 min on 2 CPU threads on 3600 train views at 96 px reached,
on 800 views of apartments/test: Spearman 0.86 overall, 0.81 furnished, 87 % on those pairs
(the baseline fit on the same 3600 views: 0.75, 0.66, 74 %).

Every term is symmetric under a horizontal flip (flips are label-preserving augmentation);
vertical flips are not (bottom-edge cuts and vertical balance are weighted differently).
"""

from __future__ import annotations

from .baseline import PIXEL_STAT_NAMES, PixelBaseline, pixel_statistics  # noqa: F401
from .calibration import (  # noqa: F401
           BARE_WALL_SHARE,
           FURNISHED_SHARE,
           calibration_report,
           pair_accuracy,
           sample_views,
           small_margin_pairs,
           spearman,
)
from .panel import Panel, Rater  # noqa: F401
from .terms import (  # noqa: F401
           BALANCE_SIGMA,
           BALANCE_VERTICAL,
           BORDER_BAND,
           BOTTOM_CUT_WEIGHT,
           CATEGORY_INTEREST,
           DEPTH_BIN_CENTRES_M,
           FAR_FILL_M,
           LUMA,
           MASS_CONFIDENCE,
           NEAR_M,
           RATER_VERSION,
           TERM_NAMES,
           TERMS,
           THIRDS_SIGMA,
           RaterWeights,
           ViewAnalysis,
           analyse,
           clearance,
           clutter,
           colourfulness,
           compute_terms,
           crop_view,
           depth_layering,
           exposure,
           main_subject,
           near_share,
           openness,
           rule_of_thirds,
           smoothstep,
           subject_area,
           truncation,
           visual_balance,
)

__all__ = ["RaterWeights", "Rater", "Panel", "crop_view", "analyse", "ViewAnalysis", "compute_terms", "TERMS",
           "TERM_NAMES", "CATEGORY_INTEREST", "pixel_statistics", "PIXEL_STAT_NAMES", "PixelBaseline", "spearman",
           "small_margin_pairs", "pair_accuracy", "calibration_report", "sample_views", "smoothstep", "RATER_VERSION",
           "FURNISHED_SHARE", "BARE_WALL_SHARE", *TERM_NAMES, "near_share"]
