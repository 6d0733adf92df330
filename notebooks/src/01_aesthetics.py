# %% [markdown]
# # 01 · Aesthetics: a simulated rater, the paper's losses, and Table I
#
# AutoPhoto's agent optimises a learned aesthetic score $\phi(s)$ of the view $s$ it sees
# (paper, Sec. 5). The paper trains $\phi$ on human judgements: AVA (votes 1-10 for photos
# of many genres) and CPC (scores of 24 crops of each image). Offline we have no humans, so
# a **transparent simulated rater** stands in for them. It reads the renderer's privileged
# depth and segmentation and scores composition the way a photographer would. The learned
# model never sees those inputs: like the paper's model, it learns from pixels and votes.
#
# This notebook: what the rater values, the AVA-like and CPC-like sets, the three losses
# with the crop and exposure augmentations, a training run (short in quick mode; the
# shipped weights otherwise), Table I against a VEN-like model and a pixel-statistics
# control, and the scores along a walk through a scene.

# %%
import json
import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import autophoto
from autophoto.aesthetics.rater import TERM_NAMES, Panel, Rater, crop_view, sample_views
from autophoto.viz import figures
from autophoto.world import make_scene

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"
WEIGHTS = Path(autophoto.__file__).parent / "weights"
print("quick mode:", QUICK)

# %% [markdown]
# ## 1. What the rater values
# Every term is a number in $[0, 1]$ computed from shares and normalised coordinates
# (formulas in `autophoto.aesthetics.rater`): subject area, rule of thirds (Liu et al.
# 2010), visual balance, truncation by the frame edge, a clear main subject, clutter,
# depth layering, clearance (no wall within ~0.8 m), openness, exposure and colourfulness
# (Hasler and Suesstrunk 2003). The score is
#
# $$q = a + b\,\frac{\sum_i w_i t_i}{\sum_i w_i},\qquad
#   \text{score} = 1 + 9\,\mathrm{clip}\big(q \cdot (1 - p_\text{near}) (1 - p_\text{expo}),\,0,\,1\big)$$
#
# where the multiplicative factors punish the egregious faults: a wall close-up, a badly
# exposed frame. Here are the best and the worst of a scene's random views:

# %%
rater = Rater()
scene = make_scene("apartments", 5)
samples = [v for _, _, _, v in sample_views([scene], 40 if QUICK else 200, size=128, seed=0)]
scores = np.array([rater.score(v) for v in samples])
order = np.argsort(scores)
best, worst = [samples[i] for i in order[::-1][:5]], [samples[i] for i in order[:5]]
figures.filmstrip(best + worst, [f"{scores[i]:.2f}" for i in order[::-1][:5]] + [f"{scores[i]:.2f}" for i in order[:5]],
                  ncols=5, title=f"{scene.name}: best (top) and worst (bottom) of {len(samples)} random views")
plt.show()
print(f"scores: mean {scores.mean():.2f}, std {scores.std():.2f}, min {scores.min():.2f}, max {scores.max():.2f}")

# %%
figures.terms_chart([rater.terms(best[0]), rater.terms(worst[0])], ["best view", "worst view"],
                    title="rater terms of the best and the worst view")
plt.show()

# %% [markdown]
# The *panel* turns the noiseless score into human-like noise: 60 raters whose weights are
# drawn log-normally around the base weights, a bias each and noise per judgement. AVA-like
# images get a histogram of votes 1-10; the preference study later asks for left / right /
# tie.

# %%
panel = Panel()
rng = np.random.default_rng(0)
votes = panel.votes(best[0], 200, rng)
fig, ax = plt.subplots(figsize=(5, 2.5))
ax.bar(range(1, 11), votes)
ax.set_xlabel("vote")
ax.set_title(f"200 panel votes for the best view (noiseless score {rater.score(best[0]):.2f}, "
             f"mean vote {np.dot(np.arange(1, 11), votes) / votes.sum():.2f})", fontsize=9)
plt.show()
print("best vs worst:", [panel.compare(best[0], worst[0], rng) for _ in range(10)])

# %% [markdown]
# ## 2. AVA-like and CPC-like sets
# Both are written in the real datasets' layouts (AVA.txt, tags.txt, images/; CPC's images/
# and CollectedAnnotationsRaw/ holding JSON inside a JSON string), so the same loaders read
# the real AVA and CPC for users who own them. Genre = room type; CPC-like images are wide
# renders (115 degrees) with 24 crops scored 1-5 by six panel raters. Held-out sets come
# from the apartments/test scenes only.

# %%
from autophoto.aesthetics.data import AVADataset, CPCDataset
from autophoto.aesthetics.recipe import ensure_sets

DATA = Path(tempfile.mkdtemp(prefix="autophoto-nb01-")) if QUICK else Path("runs/data")
paths = ensure_sets(DATA, "cpu", quick=QUICK, progress=not QUICK)
ava, cpc = AVADataset(paths["ava-train"]), CPCDataset(paths["cpc-train"])
print(f"AVA-like: {len(ava)} images, genres {sorted({ava.genre_name(g) for g in ava.genres})}")
print(f"CPC-like: {len(cpc)} images x 24 crops, score range {cpc.score_range}")
idx = np.argsort(ava.means)[:: max(1, len(ava) // 8)][:8]
figures.filmstrip([ava.image(int(i)) for i in idx],
                  [f"{ava.genre_name(ava.genres[i])}: {ava.means[i]:.2f}" for i in idx], ncols=8, tile=1.6,
                  title="AVA-like images, mean vote rising")
plt.show()
rec = cpc.records[0]
figures.crops_figure(cpc.image(0), rec.bboxes, rec.mean, title="a CPC-like image: best and worst crops (mean scores)")
plt.show()

# %% [markdown]
# ## 3. The losses (Sec. 5)
# Ranking, with $s_1$ preferred: $\ell_\text{rank}(s_1, s_2) = \max(0, \phi(s_2) - \phi(s_1) + 1)$.
# Robustness: a minimal crop (1-5 px off each side) should not change the score,
# $\ell_\text{sim}(s) = \tfrac12(\phi(s) - \phi(s_\text{min crop}))^2$, and a badly exposed copy
# ($\times 4$ or $\times 0.5$) should rank below the original, $\ell_\text{expo}(s) = \ell_\text{rank}(s, s_\text{poorly exposed})$.
# In total $\mathcal{L} = 0.6\,\ell_\text{rank} + 0.4\,(0.875\,\ell_\text{sim} + 0.125\,\ell_\text{expo})$ with $s$
# drawn uniformly from the pair, and each batch from CPC or AVA with equal probability.

# %%
from autophoto.aesthetics.losses import exposure, minimal_crop

img = ava.image(int(np.argmax(ava.means)))
crop, box = minimal_crop(img, np.random.default_rng(1), return_box=True)
figures.filmstrip([img, crop, exposure(img, 4.0), exposure(img, 0.5)],
                  ["s", f"minimal crop, kept box {box}", "over-exposed x4", "under-exposed x0.5"], tile=2.4)
plt.show()
d = np.linspace(-3, 3, 200)
plt.figure(figsize=(4, 2.5))
plt.plot(d, np.maximum(0, 1 - d))
plt.xlabel(r"$\phi(s_1) - \phi(s_2)$")
plt.ylabel(r"$\ell_{rank}$")
plt.title("hinge with margin 1", fontsize=9)
plt.show()

# %% [markdown]
# ## 4. Training
# `autophoto aesthetics train --preset cpu --out DIR` generates the sets, then trains our
# model (all three losses, AVA-like and CPC-like batches) and the VEN-like baseline (same
# backbone, CPC-like crops only, ranking loss only). The `cpu` preset is ResNet18 with blur
# pooling at width 32 and 128 px (chosen by measurement: about 3.5 ms an image on our CPU),
# trained for 4500 iterations (about 54 minutes alone on our 2-core CPU).
# In quick mode we run a few iterations to show the mechanics; otherwise we load the
# shipped weights, whose card records how they were made.

# %%
from autophoto.aesthetics.recipe import train_recipe

if QUICK:
    runs = train_recipe("cpu", DATA / "train", data_root=DATA, progress=False)
    ours_w, ven_w = runs["full"].weights, runs["ven"].weights
    log = runs["full"].log
else:
    ours_w, ven_w = WEIGHTS / "aesthetic-cpu.pt", WEIGHTS / "aesthetic-cpu-ven.pt"
    card = json.loads((WEIGHTS / "aesthetic-cpu.json").read_text())
    log = card["learning_curve"]
    print(json.dumps({k: card[k] for k in ("command", "iterations", "train_wall_s")}, indent=1))
    print(card.get("notes", ""))
figures.learning_curves(log, title="training loss (ours)")
plt.show()

# %% [markdown]
# ## 5. Table I
# On the held-out sets: crop ranking, cross-view ranking within genre, exposure ranking,
# minimal-crop stability, Spearman with the noiseless rater — and on the *furnished*
# views, where "is there furniture" no longer explains the score, Spearman and accuracy on
# within-scene pairs whose scores differ by only 0.3-1.0. The pixel-statistics row is a
# quadratic ridge regression on global image statistics: the control a learned model must
# beat. The paper's Table I (VEN vs ours): crop ranking 75.8 vs 72.2, cross-view 62.2 vs
# 84.4, exposure 81.0 vs 99.7, minimal-crop MSE 0.29 vs 0.03.

# %%
from autophoto.aesthetics.evaluate import format_table
from autophoto.aesthetics.recipe import evaluate_weights

table = evaluate_weights({"VEN-like": ven_w, "ours": ours_w}, DATA, quick=QUICK, progress=False)
print(format_table(table))

# %% [markdown]
# ## 6. Scores along a walk
# The agent will feel $\phi$ change with every step. Here is a random walk through a test
# scene, with our model's score and the rater's noiseless score side by side.

# %%
from autophoto.aesthetics.evaluate import model_score_fn
from autophoto.viz.scene3d import random_walk
from autophoto.world.navigation import Navigator
from autophoto.world.render import Renderer

walk_scene = make_scene("apartments", 1003)
nav = Navigator(walk_scene)
rng = np.random.default_rng(2)
poses, actions, _ = random_walk(nav, nav.sample_pose(rng), 12 if QUICK else 40, rng)
with Renderer(walk_scene, 128, 128) as r:
    views = [r.render(p) for p in poses]
phi = model_score_fn(ours_w)([v.rgb for v in views])
truth = np.array([rater.score(v) for v in views])
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(truth, "o-", label="rater (noiseless)")
ax2 = ax.twinx()
ax2.plot(phi, "s--", color="#e67e22", label="our model")
ax.set_xlabel("step")
ax.set_ylabel("rater score")
ax2.set_ylabel("model score")
fig.legend(loc="upper right", fontsize=8)
plt.show()
figures.filmstrip([v.rgb for v in views[:: max(1, len(views) // 8)]],
                  [f"rater {truth[i]:.1f} / model {phi[i]:.2f}" for i in range(0, len(views), max(1, len(views) // 8))],
                  ncols=8, tile=1.6)
plt.show()
