# %% [markdown]
# # 05 · Baselines and evaluation: Table II and the preference study
#
# Is the learned photographer any good? The paper (Sec. 7.2 and 7.3, Table II) compares it with
# five baselines from the same start poses of unseen scenes, and counts an episode a success when
# the captured view beats the local threshold of its start, $\phi(s_T) > \tau$. The baselines
# get 16 steps, the learned agent's median episode length in the paper, because "an unlimited
# number of steps would trivially achieve high accuracy" (Sec. 7.2): Greedy and Key Frame would
# eventually find a good view by brute force. We keep the paper's 16 for comparability, although
# our agent's own median differs (section 2 prints it).
#
# **What you will learn:**
#
# 1. the five baselines, and how each one behaves from one shared start;
# 2. why every method gets the same seeded starts (a paired comparison);
# 3. Table II: the success rate, its binomial standard error, and why Greedy has two rows;
# 4. the preference study, simulated and on a web page for real participants.
#
# Set `AUTOPHOTO_QUICK=1` for a fast run (what `make test` does): a small evaluation whose
# numbers show the mechanics only; full mode reads the shipped Table II.
#
# | symbol | meaning |
# |:---|:---|
# | $s_0$, $s_T$ | the view at the start and the captured view |
# | $\phi(s)$ | the aesthetic score of a view (notebook 01) |
# | $\tau$ | the success threshold of a start: mean + std of the bank views around it (notebook 03) |
# | $p$, $\hat p$, $N$ | a method's true and observed success rate, over $N$ episodes |
# | 16 moves, 16 actions | the baselines' two budget rules: probes free, or each probe and its undo counted |
# | sentinel | a pair of two identical views; its only honest answer is "tie" |
#
# The baselines:
#
# * **Random**: uniform random moves, then capture.
# * **Rule of Thirds**: find the salient object (the paper used BASNet; offline we use the
#   weight-free spectral residual of Hou and Zhang 2007, or the renderer's segmentation as an
#   oracle) and turn / step until it sits on a lower third intersection.
# * **Greedy**: try every move, undo it, take the best improvement; capture at a local maximum.
# * **Key Frame**: explore at random, then walk back to the best view seen.
# * **Imitation**: behaviour cloning of greedy paths to views that beat $\tau$.
#
# Greedy's probes and undos count against the budget. The paper limits "the total number of
# steps to 16" and says of Greedy that "due to the large number of actions that the policy needs
# for a single effective step, this policy is very inefficient" (Sec. 7.2), and the authors'
# public code spends two of the 16 actions on each probe (the move and its undo). That rule, the
# authors' rule as the results page `docs/results/table2.md` records it, is our **16 actions**.
# Under it our Greedy cannot finish one round of its eight probes before the budget is spent,
# so it captures at its start and scores about as Random does, far below the paper's 56.6 %. To show what Greedy's search is worth when looking is free, we also run **16 moves**
# (probes free, an oracle that sees every neighbouring view before it moves).
#
# The homes range from bright daylight to night-lit concrete, and the shipped chain (the
# aesthetic model, the agent and the imitation policy) was trained in them: `default_scorer()`
# and `make_method(name)` give it. (Why the homes span that range of light: `docs/worlds.md`.)

# %%
import json
import os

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
#
# Why one shared set of seeded starts: how hard an episode is depends mostly on where it starts
# (facing a wall in a dull corner, or already looking across a furnished room), and $\tau$
# belongs to the start. If every method drew its own starts, part of the gap between two
# methods would be the luck of their draws. With the same starts, hence the same thresholds,
# every method faces the same set of problems (a paired comparison, like testing two drugs on
# the same patients), so differences come from the methods. The starts are drawn from a seed
# per scene, so anyone can rerun exactly these episodes; and one view bank and one view cache
# per scene serve every method.

# %%
key = ("apartments", 1004)
one = P.evaluate(methods, P.eval_config([key], bank_size=BANK, episodes_per_scene=1, seed=3), scorer=scorer,
                 progress=False)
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
# All six paths in one meshcat scene (ceilings hidden), one colour a method, from the shared
# start (green sphere) to each capture (gold sphere): where the maps above need six panels, the
# 3D view shows at a glance which methods stayed put and which went somewhere.

# %%
from autophoto.viz import meshcat_viz as mv
from autophoto.viz.scene3d import show_scene

COLORS = {"random": 0x7F7F7F, "rule-of-thirds": 0x9BBB59, "greedy": 0x8064A2, "keyframe": 0xF79646,
          "imitation": 0x4BACC6, "autophoto": 0xFF3366}
with mv.open_visualizer() as session:
    show_scene(session.vis, scene)
    for m in names:
        mv.show_trajectory(session.vis, [Pose(*p) for p in recs[m]["trajectory"]], prefix=f"methods/{m}",
                           color=COLORS[m])
    mv.overview_camera(session.vis, [Pose(*p) for m in names for p in recs[m]["trajectory"]],
                       roots=("scene", "methods"))
    html = mv.save_html(session.vis, "out/05_methods.html")
    inline = session.vis.render_static(height=420)
print("standalone replay:", html, "| colours:", ", ".join(f"{P.method_label(m)} #{COLORS[m]:06x}" for m in names))
inline

# %% [markdown]
# The same six episodes as one video, played side by side from the shared start: frame $t$
# shows every method's view after its $t$-th move, and a method that has captured holds its
# photo (its score in the caption; $\tau$ is printed above the video). Watch who looks
# around, who walks and who stops at once (at most the first 40 moves are shown).

# %%
from autophoto.viz.video import caption_frames, path_views, tile_clips, write_video
from autophoto.viz.video import inline as inline_video

clips = []
for m in names:
    r = recs[m]
    path = [list(p) for p in r["trajectory"]] or [r["start_pose"]]
    if list(r["final_pose"]) != path[-1]:
        path.append(list(r["final_pose"]))  # the captured view, where a method captures another pose
    caps = [f"{P.method_label(m)}: move {i}" for i in range(len(path))]
    caps[0] = f"{P.method_label(m)}: start {r['start_score']:.2f}"
    caps[-1] = f"{P.method_label(m)}: photo {r['final_score']:.2f}"
    clips.append(caption_frames(path_views(scene, path), caps, height=128))
video = write_video(tile_clips(clips, ncols=3, max_frames=40), "out/05_methods")
print(f"{video} ({video.stat().st_size / 1e6:.1f} MB); tau of this start: {recs['random']['tau']:.2f}")
inline_video(video, width=600)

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
# `autophoto evaluate --split apartments/test --split lofts/test --json T2.json`
# (resumable with `--checkpoint`; about 3 h on our 2-core CPU, most of it Greedy's probes). Its
# result is shipped: `autophoto/weights/table2.gz`, every method's 3800 episodes with the
# commands that made them in its card, which full mode reads (`P.load_shipped_table2`, checked
# against the card's SHA-256 first). In quick mode this cell runs a small version: 2 scenes per
# family, 3 episodes each.

# %%
shipped_t2 = None if QUICK else P.load_shipped_table2()
if shipped_t2 is not None:
    results = shipped_t2
else:
    scenes = [("apartments", 1000), ("apartments", 1001), ("lofts", 2000), ("lofts", 2001)]
    eps = 3 if QUICK else 100
    by_rule = {}
    for k, rule in enumerate(("moves", "actions")):
        ms = {m: v for m, v in methods.items() if k == 0 or m not in ("autophoto", "imitation")}
        config = P.eval_config(scenes, bank_size=BANK, episodes_per_scene=eps, budget_rule=rule)
        by_rule[rule] = P.evaluate(ms, config, scorer=scorer, progress=not QUICK,
                                   checkpoint=None if QUICK else f"runs/eval/nb05.{rule}.json")
    results = P.combine_budget_rules(by_rule)
display(Markdown(P.table2_markdown(results)))

# %%
V.table2_bars(results)
plt.show()
V.episode_length_hist(results)
plt.show()

# %% [markdown]
# ### Reading the table: the standard error, and Greedy's two rows
#
# Each episode is a success or not, so with a true success rate $p$ the number of successes in
# $N$ independent episodes is binomial, and the observed rate $\hat p$ has variance $p(1-p)/N$.
# The $\pm$ is its estimate, $\sqrt{\hat p(1-\hat p)/N}$, as in the paper. It is largest at
# $p = 0.5$ and shrinks only as $1/\sqrt N$: four times the episodes halve it. The cell below
# works it out for the AutoPhoto row of the table above. It treats episodes as
# independent; episodes in the same scene share that scene, so it somewhat understates how much
# a rate would move on other homes.
#
# Greedy's two rows are the authors' rule and an oracle (see the introduction: Sec. 7.2 limits
# "the total number of steps" to 16, and the authors' code counts each probe and its undo).
# Under **16 actions**, each probe costs the
# move and its undo, so one round of eight probes takes all 16 actions before Greedy has moved
# once: it captures at its start, and its rate is about Random's. Under **16 moves**, probes
# are free: Greedy looks at some thirty neighbouring views an episode without paying for them,
# and climbs the very score the success test uses, so a local maximum of one-move neighbours
# nearly always beats mean + std. The cell below prints both rows' numbers (in quick mode, of the
# small evaluation, whose $\pm$ are large). The paper's 56.6 % lies between
# the two, and ours reproduces neither: under the authors' own rule our Greedy cannot move at all,
# so their Greedy must have differed from ours in a way the paper does not describe. Both rows are
# shown rather than one chosen.

# %%
display(Markdown(P.table2_reading(results)))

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
#
# Why this design: the order of the two images is shuffled so that a preference for the left
# (or the right) image cannot pass for a preference for the captured photo; the sentinels,
# two copies of one image, have only one honest answer, "tie", so a participant who answers
# anything else is not looking; and the test against 0.5 asks whether the captured photo is
# preferred more often than chance (ties, or answers at random, average 0.5). It is also the
# only check that does not use the aesthetic model at all: success in Table II is measured with
# the same $\phi$ the agent was trained on.

# %%
from autophoto.evaluation.study import format_study, pairs_from_records, preference_study

lofts = [r for r in results["episodes"]["autophoto"] if r["family"] == "lofts"]
pairs = pairs_from_records(lofts, n=min(64, len(lofts)), seed=0)
study = preference_study(pairs, n_participants=8 if QUICK else 46, seed=0)
print(format_study(study))
print(json.dumps({k: study[k] for k in ("n_kept", "n_dropped", "answers") if k in study}, default=str))

# %% [markdown]
# ## 5. A real study: the web page
# The numbers above come from simulated people. The study with real people is a local web page:
#
# ```
# autophoto study serve --results runs/eval/table2.json --db study.sqlite
# ```
#
# renders each pair's two photographs once (the episode's start and final poses, at 512 px), stores them beside the database, and serves
# the study on http://127.0.0.1:8765/ (this machine only; `--host` opens it on a network, with a
# warning). Each participant reads a consent page, then gets every pair in its own random order
# with the captured photo on a random side, three sentinels, a progress bar, and answers with the
# buttons or the keys left arrow / down arrow or S (same) / right arrow. Every answer is a row of
# the SQLite database, committed before the next pair is shown: a participant can close the tab
# and come back, and a server killed at any moment loses nothing.
#
# ![the study page](../docs/study_page.png)
#
# `autophoto study simulate` sends the simulated participants above through the same HTTP
# endpoints, and `autophoto study analyze --db study.sqlite` computes the same statistics from the
# database, so the simulated and the real study share one path. Here that whole path is one call,
# `simulated_web_study`: it saves the results, makes a study database with the learned agent's
# pairs (quick mode: small photos and 8 participants), sends the simulated participants through a
# server it starts in this process (only that one admits simulated participants), and analyses
# the database. The commands, the page and the database are described on the docs page of the
# command line (`docs/cli.md`, `autophoto study`).

# %%
from autophoto.evaluation.studyweb import format_analysis, simulated_web_study

n_people, n_photos = (8 if QUICK else 46), min(64, len(results["episodes"]["autophoto"]))
web = simulated_web_study(results, n_people, photos=n_photos, photo_size=96 if QUICK else 384, seed=0)
print(format_analysis(web))
same = preference_study(pairs_from_records(results["episodes"]["autophoto"], n=n_photos, seed=0),
                        n_participants=n_people, seed=0)
print("section 4's study, same pairs and participants:", format_study(same))

# %% [markdown]
# The two agree up to their standard errors, not exactly: the participants (raters, careless
# ones) are the same, but on the web page the server draws each participant's order and
# placement, as it does for a person, so their judgement noise falls on other pairs. A person's
# database is read the same way, `autophoto study analyze --db study.sqlite --json study.json
# --csv judgements.csv`, with the paper's second filter as well: a person whose median response
# time is under 1 s is dropped (`--min-median-s`); simulated participants have no reaction time
# and are exempt.

# %% [markdown]
# ## Exercises
#
# Each changes something a cell above computed. Think about the result before opening the answer:
# its code, run as a new cell at the end of the notebook (after running the notebook from the
# top), makes the change and prints what the answer discusses.

# %% [markdown]
# **Question 1.** In quick mode the Table II cell runs `eps = 3` episodes in each of 2 scenes
# per family, $N = 6$ per family. What standard error does a 50 % success rate have at that
# $N$? With `eps = 12` instead of 3, what happens to the $\pm$ values?
#
# <details><summary>Answer</summary>
#
# ```python
# se = {n: np.sqrt(0.5 * 0.5 / n) for n in (6, 24, 2000)}
# print({n: round(float(v), 3) for n, v in se.items()}, "(standard error of a 50 % rate at N episodes)")
# ```
#
# $\sqrt{0.5 \cdot 0.5 / 6} \approx 0.20$: 20 points. Two methods would have to differ by about
# 40 points before the quick table says anything about them; it shows the mechanics, not the
# result. With `eps = 12`, $N = 24$ and the standard error halves ($\sqrt{0.25/24} \approx 0.10$),
# because it falls as $1/\sqrt N$: four times the episodes for half the error. At the paper's
# $N = 2000$ it is at most about 1.1 points, which is why the paper's rows can be compared to
# a point or two.
#
# </details>

# %% [markdown]
# **Question 2.** Run the Table II evaluation of the baselines again with `budget_limit=51`
# in the `P.eval_config(...)` passed to `P.evaluate(...)`. How should Greedy's row under 16
# actions (now 51) change, and the
# rows of Random and Key Frame?
#
# <details><summary>Answer</summary>
#
# The code runs the quick mode's small evaluation (2 scenes a family, 3 episodes each) for the
# three baselines concerned; at the full protocol's 100 episodes of 38 scenes this takes hours on
# a 2-core CPU (`autophoto evaluate --methods random,greedy,keyframe --budget-limit 51 --split
# apartments/test --split lofts/test --json T2-51.json`).
#
# ```python
# small = [("apartments", 1000), ("apartments", 1001), ("lofts", 2000), ("lofts", 2001)]
# by_rule_51 = {rule: P.evaluate({m: methods[m] for m in ("random", "greedy", "keyframe")},
#                                P.eval_config(small, bank_size=BANK, episodes_per_scene=3, budget_rule=rule,
#                                              budget_limit=51), scorer=scorer, progress=False)
#               for rule in ("moves", "actions")}
# display(Markdown(P.table2_markdown(P.combine_budget_rules(by_rule_51))))
# ```
#
# Under the `actions` rule a Greedy round costs 8 probes, 8 undos and the move: 17 actions. With
# 16 it cannot afford a single round and captures at its start; with 51 it can make up to three
# moves, close to the 3-4 moves its climbs take when probes are free (README), so its success
# should rise well above Random's towards its free-probe row. Under the `moves` rule Greedy
# should change little, because it already stops at a local maximum after a few moves. The
# limit applies to every baseline in the call: Key Frame explores for longer before walking
# back to the best view it saw, and should improve; Random just ends on a random view after more
# moves, judged against its start's $\tau$, so its rate should stay low. The lesson is the
# paper's: with a larger budget the brute-force baselines close the gap, which is why the
# budget is fixed.
#
# </details>

# %% [markdown]
# **Question 3.** Run the preference study of section 4 again with `careless_rate=0.0` passed to
# `preference_study(...)`, then with `careless_rate=0.8`. What happens to the number of
# participants kept, the mean and its standard error?
#
# <details><summary>Answer</summary>
#
# ```python
# for rate in (0.0, 0.8):
#     st = preference_study(pairs, n_participants=8 if QUICK else 46, seed=0, careless_rate=rate)
#     print(f"careless_rate {rate}: {format_study(st)}")
# ```
#
# With no careless participants, every participant answers the sentinels "tie" and none is
# dropped; the mean stays about where it was, since the sentinels had already removed nearly
# all the careless ones (a random answerer passes three sentinels with probability
# $(1/3)^3 = 1/27$), and the standard error shrinks because more judgements are kept. With
# `careless_rate=0.8`, most participants are dropped: the mean of those kept is still mostly
# that of the attentive ones, but it rests on fewer judgements, so its standard error grows (of
# the 8 participants of quick mode, perhaps none remain, which `format_study` reports). The sentinels keep the mean honest;
# carelessness costs sample size rather than bias. A careless participant who slips through
# answers at random, which pulls the mean towards 0.5.
#
# </details>
