# %% [markdown]
# # 05 · Baselines and evaluation: Table II and the preference study
#
# Is the learned photographer any good? The paper (Sec. 6.2, Table II) compares it with five
# baselines from the same start poses of unseen scenes, and counts an episode a success when
# the captured view beats the local threshold of its start, $\phi(s_T) > \tau$. The baselines
# get 16 steps (the learned agent's median episode length):
#
# * **Random**: uniform random moves, then capture.
# * **Rule of Thirds**: find the salient object (the paper used BASNet; offline we use the
#   weight-free spectral residual of Hou and Zhang 2007, or the renderer's segmentation as an
#   oracle) and turn / step until it sits on a lower third intersection.
# * **Greedy**: try every move, undo it, take the best improvement; capture at a local maximum.
# * **Key Frame**: explore at random, then walk back to the best view seen.
# * **Imitation**: behaviour cloning of greedy paths to views that beat $\tau$.
#
# The paper does not say whether Greedy's probes and undos count as steps. Its Greedy
# score (56.6 %, far above Random) suggests they did not, so we run both rules:
# **16 moves** (probes free) and **16 actions** (each probe costs a move and its undo).

# %%
import json
import os
from pathlib import Path

import matplotlib.pyplot as plt
from IPython.display import Markdown, display

import autophoto
from autophoto.env.photo_env import default_scorer
from autophoto.evaluation import protocol as P
from autophoto.evaluation.methods import make_method
from autophoto.viz import evaluation as V
from autophoto.viz import figures

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"
BANK = 300 if QUICK else 2000
scorer = default_scorer()
names = ["random", "rule-of-thirds", "greedy", "keyframe", "imitation", "autophoto"]
methods = {m: make_method(m) for m in names}

# %% [markdown]
# ## 1. Every method from the same start
# One seeded start pose of an unseen apartment; each method's path on the floor plan and the
# view it captured.

# %%
key = ("apartments", 1004)
one = P.evaluate(methods, [key], episodes_per_scene=1, seed=3, scorer=scorer, bank_size=BANK, progress=False)
recs = {m: one["episodes"][m][0] for m in names}
fig, axes = plt.subplots(2, 3, figsize=(14, 9))
from autophoto.world import make_scene
from autophoto.world.navigation import Navigator, Pose

scene = make_scene(*key)
nav = Navigator(scene)
for ax, m in zip(axes.flat, names):
    r = recs[m]
    figures.topdown_map(scene, nav, path=[Pose(*p) for p in r["trajectory"]], ax=ax, labels=False,
                        title=f"{P.method_label(m)}: {r['start_score']:.2f} -> {r['final_score']:.2f} "
                              f"(tau {r['tau']:.2f}), {r['steps']} steps, {r['probes']} probes")
plt.tight_layout()
plt.show()
V.initial_vs_captured([recs[m] for m in names], k=len(names), pick="first",
                      title="initial view (top) and each method's capture (bottom): " + ", ".join(
                          P.method_label(m) for m in names))
plt.show()

# %% [markdown]
# ### What Rule of Thirds sees
# The spectral residual saliency of the start view, its dominant blob, and the lower third
# intersections it aims for.

# %%
import numpy as np

from autophoto.agents import baselines as B
from autophoto.world.render import Renderer

with Renderer(scene, 128, 128) as r:
    view = r.render(Pose(*recs["random"]["start_pose"]))
sal = B.spectral_residual_saliency(view.rgb)
ora = B.oracle_saliency(view.category_id)
fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
for ax, img, t in zip(axes, (view.rgb, sal, ora), ("view", "spectral residual saliency", "oracle (segmentation)")):
    ax.imshow(img)
    ax.set_title(t, fontsize=9)
    for x in (128 / 3, 256 / 3):
        ax.axvline(x * img.shape[1] / 128, color="w", lw=0.6)
    ax.axhline(2 * img.shape[0] / 3, color="w", lw=0.6)
    ax.axis("off")
plt.show()
print("dominant blob (spectral):", B.dominant_blob(sal))

# %% [markdown]
# ## 2. Table II
# 100 episodes per unseen scene in the paper (20 apartments and 18 lofts here: N = 2000 and
# 1800), success rate with the binomial standard error $\sqrt{p(1-p)/N}$. The full run is
# `autophoto evaluate --split apartments/test --split lofts/test --json runs/eval/table2.json`
# (resumable with `--checkpoint`); this notebook reads its JSON when it exists. In quick mode
# it runs a small version: 2 scenes per family, 3 episodes each.

# %%
full = Path("runs/eval/table2.json")
if not QUICK and full.exists():
    results = P.load_results(full)
else:
    scenes = [("apartments", 1000), ("apartments", 1001), ("lofts", 2000), ("lofts", 2001)]
    eps = 3 if QUICK else 100
    by_rule = {}
    for k, rule in enumerate(("moves", "actions")):
        ms = {m: v for m, v in methods.items() if k == 0 or m not in ("autophoto", "imitation")}
        by_rule[rule] = P.evaluate(ms, scenes, episodes_per_scene=eps, budget_rule=rule, scorer=scorer,
                                   bank_size=BANK, progress=not QUICK,
                                   checkpoint=None if QUICK else f"runs/eval/nb05.{rule}.json")
    results = P.combine_budget_rules(by_rule)
display(Markdown(P.table2_markdown(results)))

# %%
V.table2_bars(results)
plt.show()
V.episode_length_hist(results)
plt.show()

# %% [markdown]
# ## 3. Initial view vs captured photo
# A spread of the learned agent's episodes: the view it started from (top) and the photo it
# took (bottom).

# %%
V.initial_vs_captured(results["episodes"]["autophoto"], k=6)
plt.show()

# %% [markdown]
# ## 4. The preference study
# The paper showed people pairs (initial view, captured photo) in random order and asked
# which is better (left / right / tie), with three sentinel pairs of identical views per
# participant; the captured photo was preferred with score 0.63 ± 0.01 (1 = captured,
# 0.5 = tie, 0 = initial). Our participants are the simulated panel's raters, a share of them
# careless (they answer at random and the sentinels catch most of them).

# %%
from autophoto.evaluation.study import format_study, pairs_from_records, preference_study

lofts = [r for r in results["episodes"]["autophoto"] if r["family"] == "lofts"]
pairs = pairs_from_records(lofts, n=min(64, len(lofts)), seed=0)
study = preference_study(pairs, n_participants=8 if QUICK else 46, seed=0)
print(format_study(study))
print(json.dumps({k: study[k] for k in ("n_kept", "n_dropped", "answers") if k in study}, default=str))
