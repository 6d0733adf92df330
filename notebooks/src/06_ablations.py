# %% [markdown]
# # 06 · Ablations: what each design choice buys (Table III)
#
# **What you will learn:** how an ablation isolates what one design choice buys; how to read a
# row of Table III as a difference from the full model, with the standard error of a difference
# and the spread between training seeds; what the memoryless agent does differently from the
# full one, from the same starts; what the 5-action agent does with its moves; and what each
# robustness term of the aesthetic loss buys.
#
# | symbol | meaning |
# |:---|:---|
# | $\phi(s)$ | the aesthetic model's score of the view $s$ |
# | $\tau$ | the success threshold of a start: mean + std of the scores of the bank views near it |
# | $\zeta$ | the movement steps since training began (the exploration bonus fades with it) |
# | $p$, $N$ | a success rate and the number of episodes it counts |
# | $SE$ | the binomial standard error of a rate, $\sqrt{p(1-p)/N}$ |
# | drop | a variant's success rate minus the full model's, in points (percentage points) |
# | $\ell_\text{rank}, \ell_\text{sim}, \ell_\text{expo}$ | the ranking, minimal-crop similarity and exposure terms of the aesthetic loss |
# | $\lambda, \lambda_\text{sim}, \lambda_\text{expo}$ | the weights of those terms (section 5) |
#
# The paper argues its design choices with ablations (Sec. 7.5, Table III): take one piece away,
# train again with the same recipe, and measure on the same unseen homes from the same starts.
# If the row drops, the piece mattered. Five pieces are tested, in six variants (the two shaping
# terms are also removed together, the paper's first row):
#
# * **The score-difference reward** $\phi(s_{t+1}) - \phi(s_t)$, which pays the agent for every
#   move that improves the view (notebook 03). Without it the only signal about aesthetics is
#   the capture reward at the very end of an episode: a sparse reward, hard to credit to the
#   moves that earned it.
# * **The exploration bonus** $0.1 \cdot 0.9999^{\zeta}$, paid for every move whatever pose it
#   reaches ($\zeta$ counts the movement steps since training began, so it fades over training;
#   notebook 03). Without it an early policy that captures at once is never pushed to look around.
# * **The LSTM.** $\tau$ is not in the observation, so to know when a view is good *here* the
#   agent must remember what it has seen (notebook 04). Sec. 4: a memoryless agent "might
#   re-explore regions with low aesthetics, and potentially lead to a non-terminating loop".
# * **Multi-layer features.** The observation concatenates the pooled outputs of all four ResNet
#   stages; early stages describe colour, texture and layout, the last one what the aesthetic
#   head reads. Last-layer-only features keep the score but lose the rest.
# * **The 10 and 90 degree turns.** With only forward, backward and 30 degree turns (5 actions)
#   the agent can still reach every heading, but fine framing and quick looks behind take more
#   moves.
#
# Every variant is one set of `AgentConfig` overrides in `autophoto.evaluation.ablate.VARIANTS`;
# one grid point is `(variant, training seed)` and is a pure function of the grid's
# configuration, so the grid can be split across workers. The full model is retrained at the
# ablation budget too, so every row is comparable, and the full model and the w/o-LSTM variant
# get a second training seed: the spread between seeds is the part of a row's difference that
# the binomial error bar does not show.
#
# The command that makes Table III (hours on a 2-core CPU, resumable: kill it, rerun it, it
# continues; `docs/ablation-grid.md` describes its options and the grid this notebook reads):
#
# ```
# autophoto ablate --agent.preset cpu --out runs/ablate [--resume]
# ```
#
# In quick mode (`AUTOPHOTO_QUICK=1`) this notebook trains tiny variants for a few hundred
# steps, so the whole notebook runs in a few minutes; their numbers say nothing about the
# variants.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from autophoto.evaluation import ablate as A
from autophoto.evaluation.names import PAPER_TABLE_III
from autophoto.viz import evaluation as V

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"
display(Markdown("| variant | what it removes | paper: Gibson / Replica (%) |\n|:---|:---|:---:|\n" + "\n".join(
    f"| {v.label} | {v.removes} | {' / '.join(str(x[0]) for x in PAPER_TABLE_III['success_pct'][name].values())} |"
    for name, v in A.VARIANTS.items())))

# %% [markdown]
# ## 1. The grid
#
# One budget for every variant, 150k environment steps, near where the shipped agent's training
# success levels off; then every variant is evaluated with Table II's seeded starts on
# `apartments/test` and `lofts/test`. Training the grid takes hours, so full mode shows the
# shipped Table III and watches the agents shipped beside it: nothing is trained. Quick mode
# trains a tiny grid in its place (the full model and the w/o-LSTM variant, a few hundred steps
# each on two training homes, evaluated from two starts of one apartment and one loft). The
# cell is one call; which grid it reads, and how to run the whole grid, two points at a time
# or split over machines, is on the docs page `docs/ablation-grid.md`. In quick mode the view banks
# of the tiny grid's homes are built first, in a cell of their own (cached in `runs/banks`, so a
# second run finds them).

# %%
if QUICK:
    print("view banks ready:", ", ".join(f"{f}/{s}" for f, s in A.build_banks(A.quick_grid())))

# %%
nb = A.notebook_table3(quick=QUICK)
cfg, grid, t3, scorer = nb.cfg, nb.grid, nb.t3, nb.scorer  # scorer: the grid's aesthetic model
print(f"{nb.source}: {len(t3['variants'])} variants, {cfg.agent.total_steps:,} steps each")
display(Markdown(A.table3_markdown(t3)))

# %% [markdown]
# Success rate (%) ± binomial standard error per family, the paper's row beside it, then
# each variant's median episode length, its forced-capture rate (episodes that reached the
# 100-action cap without choosing CAPTURE), how far from the start it captured, in metres, how
# many distinct headings it faced in an episode, and its success against the whole home's
# threshold (mean + std of every view of the scene's bank) rather than the start's. Distance
# tells a variant that walks to a better place from one that turns on the spot; headings how
# much of the room around it an agent looked at before it captured.
#
# The full model and the w/o-LSTM variant were trained at two seeds; their rows above are seed
# 0 (the seed of every other row), with the spread between seeds in brackets, and each seed
# here:

# %%
display(Markdown(A.table3_seeds_markdown(t3)))

# %%
V.table3_bars(t3)
plt.show()

# %% [markdown]
# The training curves, one panel a variant: the training success rate over the last 200
# episodes against environment steps, smoothed over 5 logged points. Where a variant was trained
# at two seeds the line is their mean and the shaded band runs from one seed's curve to the
# other's; the full model's curve is drawn in grey in every other panel, for reference.

# %%
V.table3_learning_curves(t3)
plt.show()

# %% [markdown]
# ## 2. Drops against the full model, ours and the paper's
#
# A row of Table III means most as a difference from the full model of the same table: the
# absolute levels of our world and the paper's differ (our lofts are harder than Replica for
# the full agent), but a piece that matters should cost points in both. The error of a
# difference of two independent rates is $\sqrt{SE_1^2 + SE_2^2}$.

# %%
display(Markdown(A.table3_drops_markdown(t3)))

# %% [markdown]
# ### Reading the shipped rows
#
# What follows reads the shipped Table III (full mode); the quick mode's tiny variants above
# say nothing about the variants.
#
# * **Memory matters most, as in the paper.** Without the LSTM the agent loses the most at home
#   at both seeds (-24.3 points at seed 0, -18.7 at seed 1; the paper's -19.0), and stops
#   earliest (median 4 actions against 7). Section 3 watches it.
# * **In lofts, one training seed decides a lot.** The full model's two seeds agree at home
#   (81.2 and 84.2 %) but not in the unseen family (66.9 and 84.2 %). A lofts drop smaller than
#   about 15-20 points cannot be told from the luck of one training run; the apartments column
#   can rank the variants. To say more about lofts, train the grid again at other seeds
#   (`autophoto ablate ... --agent.seed 2 --out runs/ablate-s2`, one folder a seed) and compare rows
#   seed by seed.
# * **Where we disagree with the paper.** The 5-action agent loses more than the paper's
#   (-13.2 / -19.7 against -8.0 / -5.0): our agents turn on the spot (section 4), so the turn
#   sizes are most of their action space. Last-layer features cost little (-2.7 / -6.7 against
#   -19.4 / -15.7): the aesthetic head reads the last stage, so both variants see the score, and
#   our procedural homes vary in fewer ways than Gibson's scans, so the earlier stages' colour
#   and texture add little the policy needs (an explanation we have not measured). The shaping
#   terms cost about the paper's amount at home (-7 to -9 points).
# * **Looking around goes with success.** Across the nine trained agents, those that faced more
#   distinct headings in an episode succeeded more often (the figure below): with a local
#   threshold, the best of more headings is more likely to clear mean + std (notebook 04,
#   section 6). The cell below prints each agent's mean headings: the full model's better seed
#   looks at the most in both families (about 9 at home, 11 in lofts); the other agents mostly
#   at about 4-6, the nearest to it being the w/o-LSTM agent's second seed in lofts (about 8).

# %%
if any(f.get("mean_headings") is not None for row in t3["variants"].values() for f in row["families"].values()):
    V.headings_vs_success(t3)
    plt.show()
    for row in t3["variants"].values():
        for seed, s in sorted((row.get("seeds") or {"0": {}}).items()):
            # a seed without its own summaries is the main seed, whose summaries are the row's
            fams = s.get("families") or (row["families"] if seed == "0" else {})
            print(f"{row['label']:>24} (seed {seed}): distinct headings "
                  + ", ".join(f"{fam} {f['mean_headings']:.1f}" for fam, f in fams.items()
                              if f.get("mean_headings") is not None))

# %% [markdown]
# ## 3. Without memory: the w/o-LSTM agent beside the full agent, from the same starts
#
# Table III says how often each succeeds; it does not show *how* the memoryless agent fails.
# Both agents start from the same seeded poses of one unseen loft. Watch for what Sec. 4
# predicts: does it loop (revisit the same poses), and does it fail to stop?

# %%
from autophoto.agents.ppo import load_agent
from autophoto.constants import CAPTURE_ACTION
from autophoto.env.photo_env import AutoPhotoEnv
from autophoto.evaluation.capture import run_recorded
from autophoto.evaluation.protocol import start_states
from autophoto.viz import figures
from autophoto.world.navigation import Pose


def trained(variant):
    """The agent of one grid point: the grid's own, else the shipped agent of that very point
    (`autophoto/weights/ablate-<variant>.pt`), else trained into the grid now."""
    return A.point_agent(cfg, variant, cfg.agent.seed, grid, scorer=scorer, progress=not QUICK)


def episodes(agent, variant, key, n):
    """``n`` recorded episodes of ``agent`` from the protocol's first ``n`` starts of ``key``."""
    acfg = A.agent_config(cfg, variant, cfg.agent.seed)
    starts = start_states(key, n, seed=cfg.eval_seed)
    env = AutoPhotoEnv(scenes=[key], mode="eval", scorer=scorer, start_states=starts, bank_cache="runs/banks",
                       bank_size=cfg.agent.env.bank_size, n_actions=acfg.env.n_actions, features=acfg.env.features)
    out = []
    for _ in starts:
        env.reset()
        out.append(run_recorded(agent, env))
    scene, nav = env.scene, env.nav
    env.close()
    return out, scene, nav


key = ("lofts", 2003)
n_eps = 2 if QUICK else 10
runs = {v: episodes(trained(v), v, key, n_eps) for v in ("full", "no-lstm")}
# per agent: success, forced captures, median length, and poses revisited within an episode
behaviour = {v: A.recorded_behaviour(eps) for v, (eps, _, _) in runs.items()}
display(Markdown("| agent | episodes | success | forced | median length | revisited poses an episode |\n"
                 "|:---|---:|---:|---:|---:|---:|\n" + "\n".join(
                     f"| {A.VARIANTS[v].label} | {b['episodes']} | {b['success']:.0%} | {b['forced']:.0%} | "
                     f"{b['median_steps']:g} | {b['revisits']:.1f} |" for v, b in behaviour.items())))
display(Markdown(A.memory_reading(behaviour["no-lstm"], behaviour["full"])
                 + (" Quick mode: tiny agents, so this says nothing about the variants." if QUICK else "")))

# %%
from autophoto.constants import ACTION_NAMES

fig, axes = plt.subplots(1, 2, figsize=(11, 5))
for ax, (v, (eps, scene, nav)) in zip(axes, runs.items()):
    rec = eps[0]
    figures.topdown_map(scene, nav, path=[Pose(*s["pose"]) for s in rec["steps"]], ax=ax, legend=False)
    ax.set_title(f"{A.VARIANTS[v].label}: {rec['info']['steps']} actions, "
                 f"{'success' if rec['info']['success'] else 'below tau'}", fontsize=9)
plt.show()
for v, (eps, _, _) in runs.items():
    rec = eps[0]
    caps = [f"start {rec['steps'][0]['score']:.2f}"] + [
        f"{ACTION_NAMES[s['action']]} {s['score']:.2f}" for s in rec["steps"][1:len(rec["views"])]]
    figures.filmstrip(rec["views"][:16], caps[:16], ncols=8, title=f"{A.VARIANTS[v].label}: the first 16 views")
    plt.show()

# %% [markdown]
# The same two episodes as videos, each frame captioned with the action that led to it and its
# score: watch whether the memoryless agent comes back to views it has already seen.

# %%
from autophoto.viz.video import caption_frames, write_video
from autophoto.viz.video import inline as inline_video

for v, (eps, _, _) in runs.items():
    rec = eps[0]
    caps = [f"{A.VARIANTS[v].label}: start {rec['steps'][0]['score']:.2f}"] + [
        f"{A.VARIANTS[v].label}: {ACTION_NAMES[s['action']]} {s['score']:.2f}"
        for s in rec["steps"][1:len(rec["views"])]]
    display(inline_video(write_video(caption_frames(rec["views"], caps), f"out/06_{v}_episode")))

# %% [markdown]
# Both paths in one meshcat scene (ceilings hidden): the full agent's in red, the memoryless
# agent's in blue, from the same start (green sphere).

# %%
from autophoto.viz import meshcat_viz as mv
from autophoto.viz.scene3d import show_scene

with mv.open_visualizer() as session:
    show_scene(session.vis, runs["full"][1])
    for v, color in (("full", 0xFF3366), ("no-lstm", 0x3366FF)):
        rec = runs[v][0][0]
        mv.show_trajectory(session.vis, [Pose(*s["pose"]) for s in rec["steps"]], views=[rec["views"][-1]],
                           prefix=f"trajectory/{v}", color=color)
    mv.overview_camera(session.vis, [Pose(*s["pose"]) for v in runs for s in runs[v][0][0]["steps"]])
    html = mv.save_html(session.vis, "out/06_full_vs_no_lstm.html")
    inline = session.vis.render_static(height=420)
print("standalone replay:", html)
inline

# %% [markdown]
# ## 4. Nine actions or five: what the agents do with them
#
# The 5-action agent keeps forward, backward, the 30 degree turns and CAPTURE. Where the full
# agent uses its 90 degree turns to look behind in one move, the reduced agent needs three;
# where it uses the 10 degree turns to frame, the reduced one cannot. The action histograms and
# the episode lengths show what changed.

# %%
acts, lengths = {}, {}
for v in ("full", "five-actions"):
    eps, _, _ = runs[v] if v in runs else episodes(trained(v), v, key, n_eps)
    acts[v] = [s["action"] for r in eps for s in r["steps"][1:]]
    lengths[v] = [r["info"]["steps"] for r in eps]
fig, axes = plt.subplots(1, 2, figsize=(12, 2.8))
for ax, v in zip(axes, acts):
    V.action_histogram(acts[v], ax=ax, n_actions=A.agent_config(cfg, v, cfg.agent.seed).env.n_actions,
                       title=f"{A.VARIANTS[v].label}: {len(acts[v])} actions")
plt.show()

# %% [markdown]
# Episode lengths of every variant over the whole evaluation (every episode's length is kept in
# the Table III rows): a memoryless or a coarse-moving agent that does not know when to stop
# shows up as a long tail at the 100-action cap.

# %%
lengths_all = {row["label"]: [{"steps": n} for fam in row["families"].values() for n in fam.get("episode_steps", ())]
               for row in t3["variants"].values()}
lengths_all = {k: v for k, v in lengths_all.items() if v}
if lengths_all:
    V.episode_length_hist({"episodes": lengths_all, "config": {}}, methods=list(lengths_all),
                          title="episode lengths per variant (Table III's evaluation)")
    plt.show()

# %% [markdown]
# And where their moves go. The move mix is read back from every evaluated trajectory (a change
# of heading is a turn, a change of place a step forward or back, no change a move a wall
# blocked). Under the local threshold, turning on the spot is often enough: a stacked bar that
# is mostly blue belongs to an agent that spins and captures, green to one that walks.

# %%
if any("moves" in f for row in t3["variants"].values() for f in row["families"].values()):
    V.move_mix_bars(t3)
    plt.show()

# %% [markdown]
# ## 5. The aesthetics loss ablation: what each robustness term buys
#
# Notebook 01 builds the aesthetic model's loss (Sec. 5, eq. 3) from a ranking term and two
# robustness terms:
#
# $$L = \lambda\, \ell_\text{rank} + (1 - \lambda)\,\big(\lambda_\text{sim}\, \ell_\text{sim}
#   + \lambda_\text{expo}\, \ell_\text{expo}\big), \qquad \lambda = 0.6,\;
#   \lambda_\text{sim} = 0.875,\; \lambda_\text{expo} = 0.125 .$$
#
# The paper gives no ablation of these terms; we measure one. Each variant trains the model
# from scratch on the same training sets with the same seed at one common budget (1500
# iterations), setting a removed term's weight to 0 and keeping the others, then measures
# Table I on the same held-out views. The similarity term should show in the minimal-crop
# error (a view and the same view 1-5 px smaller should score alike) and the exposure term in
# the exposure row (a well-exposed view should beat its x4 and x0.5 copies); rank only shows
# what the ranking data teach by themselves. Two more values of $\lambda$ show how the balance
# between ranking and robustness moves the rows.
#
# ```
# autophoto aesthetics ablate-loss --out runs/loss-ablation [--resume]
# ```
#
# Full mode reads the shipped results (`autophoto/weights/loss-ablation.gz` and its card
# `loss-ablation.json`: results only, no weights)
# or runs the ablation into `runs/loss-ablation`; quick mode trains two variants for a few
# iterations on tiny sets, so its bars say nothing.

# %%
from autophoto.aesthetics import loss_ablation as LA
from autophoto.viz.aesthetics import loss_ablation_bars

la = None if QUICK else LA.load_loss_ablation()
if la is None:
    la_cfg = (LA.LossAblationConfig(iterations=20, variants=("rank", "full"), splits=("val",)) if QUICK
              else LA.LossAblationConfig())
    la_out = Path("runs/nb06_loss_quick" if QUICK else "runs/loss-ablation")
    la_data = Path("runs/nb06_loss_quick_data" if QUICK else "runs/loss-ablation-data")
    LA.data_sets(la_cfg, la_data, held_out=False, progress=not QUICK)  # the training sets, made first

# %%
if la is None:  # then the held-out sets of Table I
    LA.data_sets(la_cfg, la_data, progress=not QUICK)

# %%
if la is None:  # each variant trained from scratch, then its Table I
    la = LA.loss_ablation(la_cfg, la_out, data_root=la_data, resume=(la_out / "loss_ablation.json").exists(),
                          progress=not QUICK)
loss_ablation_bars(la)
plt.show()
for split in la["config"]["splits"]:
    display(Markdown(f"**Table I on {split}**\n\n" + LA.loss_ablation_markdown(la, split)))

# %% [markdown]
# The same numbers as differences from rank only: what adding a term buys. The exposure row
# averages two comparisons per view, the view against its x0.5 copy (easy: a dark copy shows
# less) and against its x4 copy (hard: a washed-out copy can look brighter and "airier"), so
# the x4 half is shown on its own. Errors are binomial standard errors of a difference.

# %%
if "rank" in la["variants"]:
    display(Markdown(LA.loss_ablation_effects(la)))

# %% [markdown]
# What the shipped grid shows (full mode; six models from scratch at 1500
# iterations; README, "The aesthetics loss ablation"):
#
# * The ranking data teach the ranking rows by themselves: cross-view, crop ranking and the
#   Spearman rows move by about a point at most between variants.
# * The exposure term buys the exposure row, and all of it through the x4 copy: rank only
#   prefers a view to its x0.5 copy almost always but to its washed-out x4 copy only about
#   half the time on apartments; with the term, over 93 %.
# * The similarity term buys crop stability: the minimal-crop error falls to about 0.4-0.5 of
#   rank only's on every split, and nothing else moves.
# * On the unseen lofts the terms interact: the exposure term alone makes a loft's score jump
#   under a 1-5 px crop (2.7 times rank only's error); the full loss halves that but does not
#   reach rank + sim. A robustness term can cost robustness of another kind, away from the
#   training family, which is why each is measured on a family the model never saw.

# %% [markdown]
# ## Exercises
#
# Each changes something a cell above computed. Think about the result before opening the answer:
# its code, run as a new cell at the end of the notebook (after running the notebook from the
# top), makes the change and prints what the answer discusses.
#
# **Question 1.** The paper's w/o-LSTM agent loses 19 points at home (81.7 to 62.7 %). Using
# section 3's revisit count, is our memoryless agent looping, or is it stopping too early? Which
# column of Table III separates the two?
#
# <details><summary>Answer</summary>
#
# ```python
# for v in ("full", "no-lstm"):
#     row = t3["variants"][v]
#     for fam, f in row["families"].items():
#         print(f"{row['label']:>16} {fam:>10}: median {f['median_steps']:g} actions, "
#               f"forced {100 * f['forced_capture_rate']:.1f} %, better than initial {100 * f['better_than_init_rate']:.1f} %")
#     print(f"{'':>16} section 3: {behaviour[v]['revisits']:.1f} revisited poses per episode")
# ```
#
# A looping agent revisits poses and runs to the cap: its revisits per episode and its
# forced-capture rate are high and its median length is long. An agent that stops too early
# has short episodes, few revisits, and a low better-than-initial rate. The forced-capture column
# of Table III (and the median steps) tells them apart; compare them for `no-lstm` and `full`.
# In the shipped table (full mode) the memoryless agent has the shortest median episode of all
# (4 actions against the full model's 7): it stops too early rather than loops.
#
# </details>
#
# **Question 2.** Add a variant of your own: an entry of `A.VARIANTS`, e.g. one without the time
# penalty, and a grid whose `AblationConfig(variants=...)` includes it. What does the agent do with
# its moves when moving is free?
#
# <details><summary>Answer</summary>
#
# The code trains the quick mode's tiny grid (`A.quick_grid`: a few hundred steps on two
# training homes, evaluated on one apartment and one loft: under a minute on our 2-core CPU). At
# the ablation's budget of 150k steps a variant takes about 30 minutes on a 2-core CPU, and its
# evaluation with Table II's starts more; for that, run `autophoto ablate` with the variant
# (after adding it to `VARIANTS`), or replace `A.quick_grid(...)` below by
# `A.AblationConfig(variants=("no-time-penalty",))`.
#
# ```python
# A.VARIANTS["no-time-penalty"] = A.Variant("no-time-penalty", "w/o time penalty", (("reward.time_penalty", False),),
#                                           "the per-step time penalty")
# mine = A.quick_grid(variants=("no-time-penalty",), steps=768)
# mine_out = Path("runs/nb06_no_time_penalty")
# t3_mine = A.ablate(mine, mine_out, resume=(mine_out / "ablate.json").exists(), scorer=mine.scorer(), progress=False)
# display(Markdown(A.table3_markdown(t3_mine)))
# ```
#
# Without the time penalty the only cost of a move is the discount; episodes get longer, and
# with the exploration bonus an agent can earn more by wandering than by capturing early. Look
# at the median steps and the forced-capture rate; the success rate may even rise, because the
# longer search sees more views, which is exactly why Table II caps the baselines' budget.
# A tiny quick-mode grid is too short to show it: its numbers say nothing about the variant.
#
# </details>
#
# **Question 3.** Compare the spread of our rows (section 2's drops) with the paper's. Give one
# reason a simulator can make an ablation look smaller than it is, and one experiment that would
# test it.
#
# <details><summary>Answer</summary>
#
# ```python
# drops = A.table3_drops(t3)
# for fam in ("apartments", "lofts"):
#     ours = [c[fam]["ours"] for c in drops.values() if fam in c]
#     paper = [c[fam]["paper"] for c in drops.values() if fam in c]
#     print(f"{fam}: our drops {min(ours):+.1f} to {max(ours):+.1f} points (std {np.std(ours):.1f}), "
#           f"the paper's {min(paper):+.1f} to {max(paper):+.1f} (std {np.std(paper):.1f})")
# ```
#
# When the task is easy for every variant (a local threshold that a few turns on the spot
# beat, notebook 04), every row sits near the ceiling and differences shrink: a ceiling effect.
# Re-run the grid with the scene-wide threshold (`--agent.env.tau-k 2000`, the bank's size), which
# only a walk to a better place can beat; the distance column shows whether the variants then
# differ. That grid takes as long as Table III's, hours (about 4.4 h on our 2-core CPU,
# `docs/ablation-grid.md`):
#
# ```
# autophoto ablate --agent.preset cpu --out runs/ablate-scene-tau --agent.env.tau-k 2000 --workers 2
# ```
#
# Its quick variant trains quick mode's tiny grid with the threshold of its whole 300-view bank,
# in under a minute; like every tiny grid, it shows the mechanics, not the answer:
#
# ```python
# scene_wide = A.quick_grid(env={"tau_k": 300})
# sw_out = Path("runs/nb06_scene_tau")
# t3_sw = A.ablate(scene_wide, sw_out, resume=(sw_out / "ablate.json").exists(), scorer=scene_wide.scorer(),
#                  progress=False)
# display(Markdown(A.table3_markdown(t3_sw)))
# ```
#
# </details>
