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
# Set `AUTOPHOTO_QUICK=1` for a fast run (what `make test` does): small sets, a few training
# iterations, and numbers that show the mechanics only.
#
# **What you will learn:**
#
# 1. what the simulated rater values, and how its terms make one score;
# 2. the AVA-like and CPC-like sets, and why the paper trains on pairs within a genre;
# 3. the three losses (ranking, similarity under minimal crops, exposure) and what each buys;
# 4. how the aesthetic model and the VEN-like baseline are trained, and why with blur pooling;
# 5. how to read Table I, including a pixel-statistics control that looks better than it is;
# 6. how the score moves along a walk through a home, the reward the agent will feel.
#
# | symbol | meaning |
# |:---|:---|
# | $s$, $s_1$, $s_2$ | a view (an image); in a pair, $s_1$ is the preferred one |
# | $\phi(s)$ | the learned aesthetic score of $s$ (the model's output; no fixed scale) |
# | $t_i$, $w_i$ | the rater's term $i$ (a number in $[0, 1]$) and its weight |
# | $a$, $b$ | the rater's offset and gain: $q = a + b \times$ the weighted mean of the terms |
# | $p_\text{near}$, $p_\text{expo}$ | the rater's two penalties, for a wall close-up and for bad exposure |
# | ranking margin | the hinge margin of $\ell_\text{rank}$: 1, in units of $\phi$ |
# | vote gap | how far apart the mean votes (or crop scores) of a pair must be: 0.5 (Table I's row says "margin 0.5") |
# | tie band | how close the panel's two noisy judgements must be for a "tie" |
# | $\ell_\text{rank}$, $\ell_\text{sim}$, $\ell_\text{expo}$ | the ranking, similarity and exposure losses |
# | $\lambda$, $\lambda_\text{sim}$, $\lambda_\text{expo}$ | the loss weights: 0.6, 0.875, 0.125 |
# | $\tau$ | the success threshold of notebook 03 (mean + std of the scores around a start) |
#
# "Margin" has several meanings in this field; here each has its own name (ranking margin, vote
# gap, tie band), and Table I's hardest test uses *close pairs*, pairs whose noiseless scores
# differ by only 0.3-1.0.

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
# with, in the rater's own names (`RaterWeights` in `autophoto.aesthetics.rater`):
#
# * $a$ = `offset` and $b$ = `gain`: they map the weighted mean of the terms, a number in
#   $[0, 1]$, onto $q \in [a, a + b]$, so that a view with every term at 0 still scores above 1
#   (only the penalties bring a score near the bottom) and, with $a + b < 1$, a view with every
#   term at 1 stays below 10;
# * $p_\text{near} = c_\text{near}\,\mathrm{smoothstep}(0.25, 0.8, n)$, where $n$ is the share of
#   pixels nearer than 0.8 m and $c_\text{near}$ = `near_penalty`: nothing while a quarter of
#   the frame or less is that near, the whole penalty once 80 % is (a wall close-up);
# * $p_\text{expo} = c_\text{expo}\,(1 - t_\text{exposure})$ with $c_\text{expo}$ =
#   `exposure_penalty`: a fully failed exposure term costs that share of the score.
#
# The multiplicative factors punish the egregious faults: whatever else a wall close-up or a
# badly exposed frame shows, it loses most of its score. The next cell prints the values.
# Here are the best and the worst of a scene's random views:

# %%
rater = Rater()
w = rater.weights
print(f"a = {w.offset}, b = {w.gain}, c_near = {w.near_penalty}, c_expo = {w.exposure_penalty}; "
      f"term weights {w.term_weights()}")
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
# ### Why pairs, why within a genre, and why both sets (Sec. 5)
#
# **Pairs, not absolute scores.** The agent never needs to know that a view is "a 7"; it needs
# to know which of the views it can reach is better. A pairwise ranking loss learns that order
# and nothing more: $\ell_\text{rank}(s_1, s_2)$ depends only on $\phi(s_1) - \phi(s_2)$, so it
# is unchanged when every score shifts by a constant. An offset shared by both images of a
# pair, which says nothing about composition, never has to be learnt; drawing pairs within one
# genre extends that to the offsets of genres (next paragraph).
#
# **Within a genre.** A mean vote mixes how good a photograph is with what it shows: a portrait
# and a landscape are voted by different audiences with different expectations, so "this
# landscape beats that portrait" is mostly a statement about content. The paper trains on pairs
# of one genre "because it is difficult to meaningfully rank images from different genres"
# (Sec. 5). With the content roughly fixed, what is left to rank is closer to composition,
# which is all the agent can change: from one start, all its views are of one home. Here a
# genre is a room type, and both images of an AVA-like pair come from one genre, their mean
# votes at least the vote gap (0.5) apart.
#
# **AVA and CPC together.** They supervise different comparisons. AVA ranks *different
# photographs* (other viewpoints, other content): what the agent faces when a step or a large
# turn brings a new view. CPC ranks *crops of one image*, i.e. framings of the same scene: what
# a small turn changes. Sec. 5 notes that models trained on AVA alone do poorly on CPC; the
# paper's Table I shows the converse, the crop-trained VEN ranking AVA's cross-view pairs at
# 62.2 % against 84.4 % for the model trained on both (Sec. 7.1). The agent's moves do both
# things, so it needs both orders.

# %% [markdown]
# ## 3. The losses (Sec. 5)
# Ranking, with $s_1$ preferred, and a ranking margin of 1:
#
# $$\ell_\text{rank}(s_1, s_2) = \max\big(0,\ \phi(s_2) - \phi(s_1) + 1\big).$$
#
# Robustness: a minimal crop (1-5 px off each side) should not change the score, and a badly
# exposed copy ($\times 4$ or $\times 0.5$) should rank below the original:
#
# $$\ell_\text{sim}(s) = \tfrac12\big(\phi(s) - \phi(s_\text{min crop})\big)^2,\qquad
#   \ell_\text{expo}(s) = \ell_\text{rank}(s,\ s_\text{poorly exposed}).$$
#
# In total
#
# $$\mathcal{L} = \lambda\,\ell_\text{rank} + (1 - \lambda)\big(\lambda_\text{sim}\,\ell_\text{sim}
#   + \lambda_\text{expo}\,\ell_\text{expo}\big),\qquad \lambda = 0.6,\ \lambda_\text{sim} = 0.875,\
#   \lambda_\text{expo} = 0.125,$$
#
# with $s$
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
plt.title("hinge with ranking margin 1", fontsize=9)
plt.show()

# %% [markdown]
# ### What each term buys
#
# * $\ell_\text{rank}$ gives the order. Its ranking margin of 1 also fixes the *units* of $\phi$: a
#   model that ranks correctly can be rescaled until its pairs are a ranking margin apart, so the
#   model's scores (and the threshold $\tau$ of notebook 03) are in units of this margin, not of
#   votes.
# * $\ell_\text{sim}$ buys stability under tiny shifts. A 1-5 px crop, resized back, is what a
#   camera jitter of a few pixels would give. The agent is paid $\phi(s_{t+1}) - \phi(s_t)$ for
#   a move, so any change of $\phi$ that does not come from a real change of composition is
#   paid out as reward noise; and on a robot the camera never stops on exactly the same pixel
#   twice (Sec. 5: "images should not be scored differently based on very small translations").
# * $\ell_\text{expo}$ buys exposure judgements. AVA and CPC hold only well-exposed photographs
#   (Sec. 5), so the paper's ranking data never say how a washed-out or dark frame compares with
#   a good one; walking through a home, the camera meets windows and dark corners. Our sets say
#   a little more than the paper's: the CPC-like crops include some dark and washed-out framings,
#   so a model trained on the ranking loss alone does see bad exposures. How much the term adds
#   is therefore measured, not assumed: by the loss ablation (next cell), which trains the same
#   model with and without it, and by Table I (section 5), whose VEN-like model is trained with
#   the ranking loss alone. The ablation's exposure column and its $\times 4$ column (the
#   over-exposed half of the exposure test on its own) say where the gain lies: the gain on the
#   $\times 4$ copies is about twice that on the whole test, so nearly all of it is on the
#   washed-out copy, which can look brighter and "airier" than the original, and almost none on
#   the dark $\times 0.5$ copy, which the ranking loss alone already ranks below its original.
#
# The weights say what matters most: $\lambda = 0.6$ for ranking, then
# $(1-\lambda)\lambda_\text{sim} = 0.35$ for similarity and $(1-\lambda)\lambda_\text{expo} = 0.05$
# for exposure. Ranking is the task; the other two are regularisers. A $\times 4$ or
# $\times 0.5$ copy is far from its original, so that ranking is easy to learn and a small weight
# is enough: the exposure row of Table I is near 100 % in the paper (99.7 %); section 5 prints ours.
#
# What each term buys is measured, not only argued, in notebook 06, section 5 (the loss
# ablation, `autophoto aesthetics ablate-loss`): rank only, rank + sim, rank + expo, the full
# loss and two other values of $\lambda$, each trained from scratch at one budget and measured
# with this notebook's Table I. Its shipped results (`autophoto.aesthetics.loss_ablation`), as differences from rank only: the exposure row, its $\times 4$ half on its own, and
# the minimal-crop error as a ratio.

# %%
from IPython.display import Markdown, display

from autophoto.aesthetics import loss_ablation as LA

display(Markdown(LA.loss_ablation_effects(LA.load_loss_ablation())))

# %% [markdown]
# ## 4. Training
# `autophoto aesthetics train --preset cpu --out DIR` generates the sets, then trains our
# model (all three losses, AVA-like and CPC-like batches) and the VEN-like baseline (same
# backbone, CPC-like crops only, ranking loss only). The `cpu` preset is ResNet18 with blur
# pooling at width 32 and 128 px (chosen by measurement: about 3.5 ms an image on our CPU),
# trained for 4500 iterations (about 54 minutes alone on our 2-core CPU).
# In quick mode we run a few iterations to show the mechanics; otherwise we load the
# shipped weights, whose card records how they were made.
#
# **Why blur pooling (Sec. 6.1).** A ResNet halves its resolution by keeping every second value
# of a feature map. Without low-pass filtering first, that subsampling aliases: shift the input
# by one pixel and a different half of the values survives, so the output can change far more
# than the image did (Zhang 2019, "Making Convnets Shift-Invariant Again"). Blur pooling filters
# with the binomial kernel $[1,2,1]^\top[1,2,1]/16$ before the stem's max-pool subsamples and
# before each later stage's stride-2 step, which removes most of the frequencies that alias, so
# $\phi$ varies smoothly when the view shifts a little. It is the architectural half of what
# $\ell_\text{sim}$ trains: a score that does not flicker under small camera motion, hence a
# reward that follows composition rather than where the pixel grid happens to fall. The price
# is time: on our 2-core CPU a forward pass of the width-32 ResNet18 at 128 px (eager PyTorch,
# batches of 8) took 30-50 % longer with blur pooling than the same network without it, measured
# when the `cpu` preset was chosen. Part of that is the filter; part is that each downsampling
# block's first convolution runs at full resolution (stride 1) before the blurred subsampling.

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
display(Markdown(format_table(table)))

# %% [markdown]
# ### Reading Table I
#
# The pixel-statistics control can match or beat the VEN-like model on cross-view pairs and have
# a lower minimal-crop error than ours. Neither makes it a better aesthetic model, and the next cell
# says, from the numbers above, where it stands:
#
# * **Cross-view pairs** are two different photographs of one genre, and what separates a
#   well-voted view from a poorly voted one is often global: furniture in view or a bare wall,
#   daylight or a dim corner. Global statistics (brightness, contrast, colourfulness, edge
#   density) see exactly that. The VEN-like model was trained on crops of one image only, where
#   those global differences never occur, so it never learnt to use them: a control and a
#   crop-trained model can reach similar accuracies for different reasons.
# * **The minimal-crop error** is small for any scorer whose scores barely move, and a 1-5 px crop
#   leaves global statistics nearly unchanged: a constant score would have an error of zero.
#   That is stability, not judgement. Dividing the error by the variance of each scorer's own
#   scores (the z-scored row) asks how much a crop moves the score *relative to how much the
#   scorer tells views apart*, which is the comparison that matters for a reward.
# * **The furnished views and the close pairs** are where global statistics stop explaining the
#   score: with furniture in every view, what is left is composition. That is the test a learned
#   model must pass against the control.

# %%
from autophoto.aesthetics.evaluate import table1_reading

display(Markdown(table1_reading(table)))
ex = {n: 100 * table[n]["exposure"] for n in ("VEN-like", "ours")}
print(f"exposure ranking: VEN-like {ex['VEN-like']:.1f} %, ours {ex['ours']:.1f} % "
      f"({ex['ours'] - ex['VEN-like']:+.1f} points for the exposure loss and the AVA-like pairs)")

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

# %% [markdown]
# ## 7. What the model learned, in pictures
# Table I as bars: the accuracies (50 % is chance for a pair), the correlations with the
# rater, and the minimal-crop error, where lower means a score that a small crop does not move.

# %%
from autophoto.viz.aesthetics import score_scatter, shift_stability, table1_bars

table1_bars(table, title="Table I on apartments/test" + (" (quick sets)" if QUICK else ""))
plt.show()
score_scatter(truth, phi, title="the walk's views")
plt.show()

# %% [markdown]
# **Blur pooling, measured.** Slide the frame sideways by $s$ = 1 to 8 pixels (the same view,
# a slightly panned camera) and measure how much $\phi$ changes, with the shipped model as
# trained and with the same weights subsampling without the blur
# (`autophoto.aesthetics.model.without_blur`). An aliasing network's score jumps at the first
# pixel of shift; the blurred one changes gradually, in proportion to how much of the picture
# really changed. That is the property the agent needs from its reward: a 10-degree turn should
# change the score by what the turn shows, not by where the pixel grid falls.
#
# **A caveat: this comparison is confounded.** It strips the blur from a network *trained with
# it*, so the no-blur curve measures aliasing and, at once, weights that never learnt to work
# without the filter. The clean comparison is a model of the same architecture trained without
# blur pooling, by the same recipe; none is shipped and the recipe has no switch for it, so the
# gap below may overstate what blur pooling buys against a network trained without it.

# %%
from autophoto.aesthetics.evaluate import shift_sensitivity

with Renderer(walk_scene, 128 + 8, 128) as r:  # 8 px wider than the model's input
    wide = [r.render(p).rgb for p in poses[:: 2 if QUICK else 1]]
shipped = WEIGHTS / "aesthetic-cpu.pt"
curves = {"with blur pooling (as trained)": shift_sensitivity(shipped, wide, max_shift=8),
          "same weights, no blur": shift_sensitivity(shipped, wide, max_shift=8, blur=False)}
shift_stability(curves, title=f"score change under small shifts ({len(wide)} views)")
plt.show()
print({k: round(float(v[1]), 3) for k, v in curves.items()}, "(mean |change| at a 1 px shift)")

# %% [markdown]
# ## Exercises
#
# Each changes something a cell above computed. Think about the result before opening the answer:
# its code, run as a new cell at the end of the notebook (after running the notebook from the
# top), makes the change and prints what the answer discusses.

# %% [markdown]
# **Question 1.** Ask the panel of the panel cell to compare `best[0]` with `best[1]` instead of
# `worst[0]`, ten times. How do the ten answers change, and what does that say about which
# training pairs carry information?
#
# <details><summary>Answer</summary>
#
# ```python
# print("best vs worst:      ", [panel.compare(best[0], worst[0], rng) for _ in range(10)])
# print("best vs second best:", [panel.compare(best[0], best[1], rng) for _ in range(10)])
# print(f"noiseless scores: best {rater.score(best[0]):.2f}, second best {rater.score(best[1]):.2f}, "
#       f"worst {rater.score(worst[0]):.2f}")
# ```
#
# Best against worst, nearly every answer is `'a'`: the two noiseless scores are far apart
# compared with the noise of one judgement. `best[0]` and `best[1]` are the two best views of
# the same scene, close in noiseless score, so the judgement noise and the differences between
# the raters' weights decide: expect a mix of `'a'`, `'b'` and `'tie'`. A pair that close is
# mostly noise as a training signal. That is why training pairs are drawn at least the vote gap
# apart in mean vote, and why the hardest test in Table I is the close pairs, within-scene pairs
# only 0.3-1.0 apart, where real differences are of the same order as the raters' disagreement.
# Note also that `compare` asks one rater about both views, so that rater's bias cancels; a
# mean vote (`panel.votes`) keeps the biases of whoever voted.
#
# </details>

# %% [markdown]
# **Question 2.** Draw the hinge of the hinge cell with a ranking margin of 0.5, `np.maximum(0, 0.5 - d)`,
# beside the ranking margin of 1. If the whole training used ranking margin 0.5 instead of 1, would the model
# rank views differently? What would change for the agent?
#
# <details><summary>Answer</summary>
#
# ```python
# plt.figure(figsize=(4, 2.5))
# plt.plot(d, np.maximum(0, 1 - d), label="margin 1")
# plt.plot(d, np.maximum(0, 0.5 - d), label="margin 0.5")
# plt.xlabel(r"$\phi(s_1) - \phi(s_2)$")
# plt.legend(fontsize=8)
# plt.show()
# # scores of a margin-1 model, halved: each hinge term halves, a squared difference quarters
# s1, s2 = np.random.default_rng(0).normal(size=(2, 1000))
# hinge = {m: np.maximum(0, s2 / k - s1 / k + m).mean() for m, k in ((1.0, 1), (0.5, 2))}
# sim = {k: (0.5 * (s1 / k - s2 / k) ** 2).mean() for k in (1, 2)}
# print(f"hinge: margin 1 {hinge[1.0]:.4f}, margin 0.5 at half the scale {hinge[0.5]:.4f} (ratio {hinge[1.0] / hinge[0.5]:.2f}); "
#       f"squared difference ratio {sim[1] / sim[2]:.2f}")
# ```
#
# The orders it can represent are the same: multiply every score of a margin-1 model by 0.5 and
# each hinge term becomes exactly half of what it was, with the same ranking. The ranking margin sets the
# units of $\phi$. The terms do not all scale alike, though: $\ell_\text{sim}$ is a squared
# difference, so halving the scores divides it by four while the hinge terms only halve. At
# ranking margin 0.5 the similarity term therefore weighs relatively less against ranking than the
# paper's weights suggest. For the agent, the reward adds score differences to fixed constants
# (the exploration bonus 0.1, the time penalty $0.005\,t$, the $\pm 1$ of CAPTURE; notebook
# 03). Halving the units of $\phi$ halves the score-difference term against those constants,
# so the time penalty and the capture reward weigh twice as much. The success test itself,
# $\phi(s_T) > \tau$, is unchanged, since $\tau$ is computed from the same scores.
#
# </details>

# %% [markdown]
# **Question 3.** Print the change of the model's score at each step of the walk of section 6
# beside the action that caused it. Which actions change the score most, which least, and why
# does that matter for the agent?
#
# <details><summary>Answer</summary>
#
# ```python
# from autophoto.constants import ACTION_NAMES
#
# for a, dphi in zip(actions, np.diff(phi)):
#     print(f"{ACTION_NAMES[a]:9s} {dphi:+.3f}")
# by_action = {}
# for a, dphi in zip(actions, np.diff(phi)):
#     by_action.setdefault(ACTION_NAMES[a], []).append(abs(dphi))
# print({name: round(float(np.mean(v)), 3) for name, v in sorted(by_action.items())}, "(mean |change| per action)")
# ```
#
# Expect the 10-degree turns to change the score least on average and the 90-degree turns most:
# with a 90-degree field of view, a 10-degree turn keeps most of the frame in view, while a
# 90-degree turn shows an entirely different one. Steps of 0.25 m lie in between, and change a
# lot when they bring a wall close. A move that collided leaves the pose, hence the view,
# unchanged: its difference is zero up to rounding. One walk of 40 steps is a small sample, so
# single steps can break the pattern. These differences are exactly the agent's shaping reward
# (notebook 03). Because the score is smooth under small changes (blur pooling, $\ell_\text{sim}$),
# fine turns are a tool for adjusting a composition, and large turns the way to explore; the
# paper added the 10- and 90-degree turns for those two roles (Sec. 4).
#
# </details>
