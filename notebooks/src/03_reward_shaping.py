# %% [markdown]
# # 03 · Reward shaping: view banks, the local threshold, and the paper's reward
#
# An episode succeeds when the captured view beats a *local* threshold $\tau$: the mean
# plus the (population) standard deviation of the scores of random views near the start
# (paper, Sec. 6.2). Moves earn the score improvement, a decaying exploration bonus and a
# time penalty (Sec. 4):
#
# $$r_t = \phi(s_{t+1}) - \phi(s_t) + 0.1 \cdot 0.9999^{\zeta} - 0.005\,t,\qquad
#   r_T = \begin{cases} +1 & \phi(s_T) > \tau \\ -1 & \text{otherwise}\end{cases}$$
#
# with $\zeta$ the movement steps since training began and $t$ the moves already made in the
# episode.
#
# **What you will learn:** what a scene's view bank is and how $\tau$ is computed from it for a
# start pose, under the two region rules; why the threshold is mean + std and local; each reward
# term along a scripted episode, and why the score differences telescope; how the exploration
# bonus fades and how the time penalty adds up; why training re-draws low starts; and the
# episode replayed in meshcat.
#
# | symbol | meaning |
# |:---|:---|
# | $s_t$ | the view after $t$ moves; $s_T$ the view captured at the end |
# | $\phi(s)$ | the aesthetic model's score of the view $s$ |
# | $r_t$, $r_T$ | the reward of a move, and of CAPTURE |
# | $\tau$ | the success threshold of a start: $\mu + \sigma$ of the bank views in its local region |
# | $\mu$, $\sigma$ | the mean and the (population) standard deviation of those views' scores |
# | $K$, $r$ | the region's size: the $K$ nearest bank views (the paper), or those within $r$ metres (the authors' code) |
# | $N$ | the number of views in a scene's bank |
# | $\zeta$ | the movement steps since training began |
# | $t$ | the moves already made in the episode |
# | $\Phi$ | the standard normal distribution function |

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

import autophoto
from autophoto.env.photo_env import default_scorer
from autophoto.env.rewards import RewardConfig
from autophoto.env.threshold import beat_rate, build_bank, local_region, threshold
from autophoto.viz import figures
from autophoto.world import make_scene
from autophoto.world.navigation import Navigator

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"
N_BANK = 300 if QUICK else 2000  # the paper's banks hold 2000 views
scorer = default_scorer()
scene = make_scene("apartments", 1001)
nav = Navigator(scene)
bank = build_bank(scene, scorer.score, scorer.hash, n=N_BANK, cache_dir="runs/banks", progress=not QUICK,
                  navigator=nav)
print(f"{scene.name}: {len(bank)} views, scene mean {bank.scene_mean:.3f}, std {bank.scene_std:.3f}")

# %% [markdown]
# ## 1. The view bank and the local region
# Each dot is a random navigable pose coloured by the shipped model's score of its view.
# The K = 100 nearest samples of the start (paper) and all samples within 2 m (the
# authors' code) give slightly different thresholds.

# %%
start = nav.sample_pose(np.random.default_rng(4))
k = min(100, len(bank))
fig, axes = plt.subplots(1, 2, figsize=(13, 5))
for ax, rule in zip(axes, ("knn", "radius")):
    reg = local_region(bank, start.x, start.y, rule=rule, k=k)
    tau = threshold(bank, start, rule=rule, k=k, fallback="knn")
    figures.bank_map(scene, bank, nav, start=start, region=reg, ax=ax,
                     title=f"{rule}: {len(reg)} samples, tau = {tau:.3f}")
plt.show()
from IPython.display import Markdown, display

taus = [(f"K = {kk} nearest", threshold(bank, start, k=kk)) for kk in (25, 50, 100, 200) if kk <= len(bank)]
taus += [(f"within r = {r} m", threshold(bank, start, rule="radius", r=r, k=k, fallback="knn")) for r in (1.0, 2.0, 3.0)]
display(Markdown("| region | tau |\n|:---|---:|\n" + "\n".join(f"| {name} | {t:.3f} |" for name, t in taus)))

# %% [markdown]
# A view that captures at once succeeds when it beats $\tau$ at its own position; over the
# bank that share is what a Random baseline scores (the paper: about 13 %).

# %%
print(f"beat tau (K nearest): {100 * beat_rate(bank, k=k):.1f} %, "
      f"(radius 2 m): {100 * beat_rate(bank, rule='radius', k=k):.1f} %")

# %% [markdown]
# ### Why mean + std, and why a local threshold
#
# $\tau = \mu + \sigma$ of the $K$ nearest bank views (Sec. 6.2). If the scores of the views
# around the start were normally distributed, a view would beat $\tau$ with probability
# $1 - \Phi(1) \approx 0.16$, where $\Phi$ is the standard normal distribution function:
# success means a photo in roughly the top 16 % of the views near the start, the paper's
# reading. Real scores need not be normal, so the share is measured rather than assumed: the
# paper reports about 13 %, and the README's three test apartments give 13.8-16.6 % with
# $K = 100$.
#
# Why local rather than one threshold for a whole home, or for all homes: the paper wants a
# threshold that is "scene dependent and invariant to the scene size" (Sec. 3), because
# "aesthetics can vary across scenes and across sub-regions within a scene" (Sec. 6.2). With a
# global threshold, a start in a bare hallway would be nearly hopeless within a short episode
# and a start in the best room trivial, so success would measure where the agent was dropped
# more than how well it photographs. Success would also follow a home's score level: in the
# homes' score levels (`docs/results/scenes.md`) the night-lit lofts have $\tau$ far below the
# bright apartments'.
# The local threshold asks the same question everywhere: can you take a better photo than is
# typical *around here*, in a few moves? And since $K = 100$ of $N = 2000$ uniformly placed
# samples is always 5 % of a home's samples, the region grows with the home; the radius rule
# of the authors' code fixes its area instead.

# %% [markdown]
# ## 2. The reward terms along a scripted episode
# A scripted photographer: turn left in 30-degree steps, step forward twice, then capture.

# %%
from autophoto.env.photo_env import AutoPhotoEnv

env = AutoPhotoEnv(scenes=[("apartments", 1001)], scorer=scorer, bank_size=N_BANK, bank_cache="runs/banks",
                   mode="eval")
obs, info = env.reset(seed=4)
from autophoto.constants import ACTION_NAMES
from autophoto.viz.rewards import reward_bars

cfg = env.reward_cfg
script = [1, 1, 1, 0, 0, 5, 3]
trace, rewards, views, poses = [], [], [env.render()], [info["start_pose"]]
for a in script:
    before = {"action": a, "phi_prev": env.phi, "zeta": env.zeta.value, "t": env.t}
    obs, r, term, trunc, info = env.step(a)
    trace.append({**before, "phi": env.phi})
    rewards.append(r)
    views.append(env.render())
    poses.append(env.pose)
    if term or trunc:
        break
tau = info["tau"]
terms = cfg.episode_terms(trace, tau)
assert np.allclose([sum(t.values()) for t in terms], rewards)  # the env paid exactly these terms
print(f"tau = {tau:.3f}, final score {info['final_score']:.3f}, success {info['success']}")
labels = [ACTION_NAMES[s["action"]] for s in trace]
reward_bars(terms, step_labels=labels, title="the reward of each step, term by term")
plt.show()
figures.filmstrip(views, ["start"] + [f"{n}  r={r:+.2f}" for n, r in zip(labels, rewards)], ncols=8, tile=1.7)
plt.show()

# %% [markdown]
# The same episode as the camera saw it (an H.264 MP4 where the installed OpenCV encodes one,
# else a GIF; `autophoto capture` writes one beside its filmstrip).

# %%
from autophoto.viz.video import caption_frames, inline, write_video

caps = ["start"] + [f"{k + 1}: {n}  r={r:+.2f}" for k, (n, r) in enumerate(zip(labels, rewards))]
inline(write_video(caption_frames(views, caps), "out/03_episode"))

# %% [markdown]
# ### Why the score differences do not bias the photo
#
# Over an episode of $T$ moves the score-difference terms telescope: every intermediate score
# appears once with each sign and cancels,
#
# $$\sum_{t=0}^{T-1} \big(\phi(s_{t+1}) - \phi(s_t)\big) = \phi(s_T) - \phi(s_0).$$
#
# Their total depends only on where the episode ends, not on the path: a detour, a loop back to
# a view already seen, or a wobble of left and right turns earns nothing. This is
# potential-based shaping (Ng, Harada and Russell 1999) with the aesthetic score as the
# potential. Ng et al. show that, for any potential $\psi$ of the states, adding rewards of the
# form $\gamma\,\psi(s') - \psi(s)$ leaves the optimal policy unchanged; here $\psi = \phi$, and
# the total is $-\phi(s_0)$, fixed by a start the agent does not choose, plus $\phi(s_T)$, which
# orders final views exactly as the success test $\phi(s_T) > \tau$ does. So the shaping does
# not change which final view is best. What it is meant to change is how fast the agent learns:
# instead of one $\pm 1$ at the end of an episode, every move says at once whether the view got
# better.
#
# What the ablations show is less direct. The paper's Table III (Sec. 7.5) reports only final
# success: without the score difference 74.4 / 66.7 % (Gibson / Replica) against 81.7 / 77.8 %
# for the full reward; it shows no learning curves, so it does not measure the speed. Our
# ablation does record them (notebook 06, section 1, one training seed a variant): there the
# training success of the agent without the score difference rises with the other variants'
# curves, slower than the full model's in the middle of training but within the spread of the
# others, while its final success on unseen homes is lower (notebook 06, section 2). Faster
# learning is therefore the argument for the term, not something either ablation shows.
#
# Two small caveats. PPO maximises a *discounted* return ($\gamma = 0.99$, notebook 04), for
# which the exact telescoping form is $\gamma\phi(s_{t+1}) - \phi(s_t)$; the reward here differs
# from it by $(1-\gamma)\,\phi(s_{t+1})$ a move, a small term that depends on the level of
# $\phi$. And since CAPTURE carries no score-difference term, $\phi(s_T)$ stays in the return
# beside the $\pm 1$ (Ng et al.'s form would also subtract the potential at the end): strictly,
# the reward is potential-based shaping plus a graded terminal bonus $\phi(s_T)$, so above
# $\tau$ a better photo still earns more.
#
# ### How the time penalty adds up
#
# The move made after $t$ earlier moves costs $\beta t$ with $\beta = 0.005$: the first move
# is free, and each later one costs more than the one before. After $n$ moves an episode has
# paid
#
# $$\beta \sum_{t=0}^{n-1} t = \beta\,\frac{n(n-1)}{2} = 0.0025\,n(n-1),$$
#
# that is 0.6 after 16 moves (the baselines' budget, notebook 05), 0.95 after 20 and 2.03 after
# 29. Beyond about 29 moves the accumulated penalty exceeds the whole difference between a
# failed and a successful capture ($-1$ against $+1$); at the cap (99 moves, then a forced
# capture in evaluation) it would be about 24. Growing per move, the penalty acts as a soft
# deadline rather than a fixed price: explore briefly, then commit. At the start of training
# the exploration bonus (next section) outweighs it for the first 20 moves of an episode
# ($0.005\,t < 0.1$ for $t < 20$), which is what lets an untrained agent wander instead of
# capturing at once.

# %% [markdown]
# Both facts, on the episode above: the score-difference terms sum to $\phi(s_T) - \phi(s_0)$
# whatever the path, and the time penalty paid is $0.0025\,n(n-1)$ after $n$ moves. Then the
# same episode under the ablations' switches (`RewardConfig(score_diff=False)` and the others,
# Table III): each removes one colour from the bars, and only the full reward tells the agent
# at every step whether its view improved.

# %%
from dataclasses import replace

moves = [s for s in trace if s["action"] != 3]
diff_total = sum(t.get("score_diff", 0.0) for t in terms)
print(f"sum of score differences {diff_total:+.4f} = phi(s_T) - phi(s_0) = "
      f"{moves[-1]['phi'] - moves[0]['phi_prev']:+.4f}")
n = len(moves)
print(f"time penalty after {n} moves: {sum(t.get('time_penalty', 0.0) for t in terms):.4f} "
      f"= -0.0025 n (n - 1) = {-0.0025 * n * (n - 1):.4f}")
variants = {"full reward": cfg, "w/o score difference": replace(cfg, score_diff=False),
            "w/o exploration": replace(cfg, exploration=False), "w/o time penalty": replace(cfg, time_penalty=False)}
fig, axes = plt.subplots(1, 4, figsize=(16, 3.2), sharey=True)
for ax, (name, c) in zip(axes, variants.items()):
    t_ = c.episode_terms(trace, tau)
    reward_bars(t_, ax=ax, step_labels=labels, title=f"{name}: return {sum(sum(x.values()) for x in t_):+.2f}")
    ax.tick_params(axis="x", labelrotation=60)
fig.tight_layout()
plt.show()
assert RewardConfig() == cfg  # the env's reward is the paper's

# %% [markdown]
# ## 3. The exploration schedule
# $0.1 \cdot 0.9999^\zeta$ pays for moving early in training and fades after ~50 k steps,
# leaving the score difference and the time penalty to shape behaviour.

# %%
z = np.arange(0, 60_000, 100)
plt.figure(figsize=(5, 2.8))
plt.plot(z, RewardConfig().exploration_schedule(z))
plt.xlabel(r"$\zeta$ (movement steps since training began)")
plt.ylabel("exploration bonus")
plt.show()

# %% [markdown]
# ## 4. Why re-sampling low starts helps
# Starts scoring below scene mean - std (wall close-ups) make easy, uninformative
# episodes: any move improves the score. Training re-draws them (up to 10 tries);
# evaluation never does.

# %%
rng = np.random.default_rng(0)
raw = np.array([scorer.score([env.renderer.render_rgb(nav.sample_pose(rng))])[0] for _ in range(40 if QUICK else 200)])
low = bank.scene_mean - bank.scene_std
train_env = AutoPhotoEnv(scenes=[("apartments", 1001)], scorer=scorer, bank_size=N_BANK, bank_cache="runs/banks")
kept = []
for s in range(20 if QUICK else 100):
    train_env.reset(seed=s)
    kept.append(train_env.start["score"])
plt.figure(figsize=(5, 3))
plt.hist(raw, bins=20, alpha=0.6, label="random starts")
plt.hist(kept, bins=20, alpha=0.6, label="training starts (re-drawn)")
plt.axvline(low, color="k", ls="--", label="mean - std")
plt.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## 5. The episode in meshcat
# The scripted episode's path and views, replayed; the captured view floats above the camera.

# %%
from autophoto.viz import meshcat_viz as mv
from autophoto.viz.scene3d import show_episode

os.makedirs("out", exist_ok=True)
with mv.open_visualizer() as session:
    show_episode(session.vis, scene, poses, views, fps=2)  # opens above the path
    html = mv.save_html(session.vis, "out/03_episode.html")
    inline = session.vis.render_static(height=420)
env.close()
train_env.close()
print(html)
inline

# %% [markdown]
# ## Exercises
#
# Each changes something a cell above computed. Think about the result before opening the answer:
# its code, run as a new cell at the end of the notebook (after running the notebook from the
# top), makes the change and prints what the answer discusses.

# %% [markdown]
# **Question 1.** Replay the scripted episode with `script = [1] * 12 + [3]` (twelve 30-degree
# left turns, a full circle, then CAPTURE) and sum each reward term over the episode. What do the
# three sums of the moves come to? Then set `env.zeta.value = 50_000` on the line after
# `env.reset(seed=4)` and replay it: what changes?
#
# <details><summary>Answer</summary>
#
# The answer's code replays the scripted-episode cell's loop in a fresh environment (the one
# above was closed in section 5):
#
# ```python
# env = AutoPhotoEnv(scenes=[("apartments", 1001)], scorer=scorer, bank_size=N_BANK,
#                    bank_cache="runs/banks", mode="eval")
#
#
# def replay(script, zeta=None):
#     """The scripted-episode cell's loop for another script; each reward term summed."""
#     obs, info = env.reset(seed=4)
#     if zeta is not None:
#         env.zeta.value = zeta  # after the reset, which restarts zeta at 0
#     trace = []
#     for a in script:
#         before = {"action": a, "phi_prev": env.phi, "zeta": env.zeta.value, "t": env.t}
#         obs, r, term, trunc, info = env.step(a)
#         trace.append({**before, "phi": env.phi})
#         if term or trunc:
#             break
#     terms = env.reward_cfg.episode_terms(trace, info["tau"])
#     return {name: round(sum(t_.get(name, 0.0) for t_ in terms), 4)
#             for name in ("score_diff", "exploration", "time_penalty", "capture")}
#
#
# sums = replay([1] * 12 + [3])
# late = replay([1] * 12 + [3], zeta=50_000)
# print("zeta from 0:     ", sums)
# print("zeta from 50,000:", late)
# ```
#
# The camera ends where it started (headings live on a 10-degree lattice), so the final view is
# the start view and the score differences sum to zero, up to rounding, however much the score
# rose and fell on the way: the telescoping sum above. The time penalty sums to
# $-0.005\,(0 + 1 + \dots + 11) = -0.33$. The seeded reset restarts $\zeta$ at 0, so every move
# earns nearly the full bonus of 0.1, about $+1.2$ in all: the loop pays about $+0.87$ net,
# which is the point of the exploration bonus early in training. With $\zeta = 50{,}000$
# the bonus is $0.1 \cdot 0.9999^{50000} \approx 0.0007$ a move, and the same loop costs about
# $-0.32$: once the bonus has faded, a loop is pure loss. The CAPTURE reward is the same in both
# runs, and the same as capturing at once: same view, same $\tau$.
#
# </details>

# %% [markdown]
# **Question 2.** Replay `script = [5] * 29 + [3]` (29 ten-degree left turns, then CAPTURE) with
# Question 1's `replay`, and compare the total time penalty with the CAPTURE reward.
#
# <details><summary>Answer</summary>
#
# ```python
# sums = replay([5] * 29 + [3])
# print(sums)
# ```
#
# The time penalty is $-0.0025 \cdot 29 \cdot 28 = -2.03$, more than the 2 that separates a failed
# capture ($-1$) from a successful one ($+1$). Counting only the time penalty and the CAPTURE
# reward (the score differences depend on the views; the exploration bonus, still about 0.1 a
# move in this freshly seeded env, fades during training), a successful capture after 29 moves
# returns less than capturing at once and failing. The last move
# alone costs $0.005 \cdot 28 = 0.14$. A trained agent therefore has a strong reason to decide
# within a few tens of moves, and an episode that runs to the cap of 100 actions has paid far
# more than any capture can return.
#
# </details>

# %% [markdown]
# **Question 3.** Compute $\tau$ for section 1's start and the beat rate with
# `k = min(20, len(bank))` instead of 100 (in the cell that draws the two maps, and the beat-rate
# cell after it); then with `k = 2`. What happens to the region, to $\tau$ and to the beat rate?
#
# <details><summary>Answer</summary>
#
# ```python
# fig, ax = plt.subplots(figsize=(6.5, 5))
# reg = local_region(bank, start.x, start.y, k=20)
# figures.bank_map(scene, bank, nav, start=start, region=reg, ax=ax, title=f"knn, K = 20: {len(reg)} samples")
# plt.show()
# rates = {}
# for kk in (2, 20, 100, len(bank)):
#     rates[kk] = beat_rate(bank, k=kk)
#     print(f"K = {kk:4d}: tau = {threshold(bank, start, k=kk):.3f}, beat rate {100 * rates[kk]:.1f} %")
# print(f"scene-wide mean + std: {bank.scene_mean + bank.scene_std:.3f}")
# ```
#
# With $K = 20$ the region on the map is a small patch around the start, and $\tau$ rests on
# fewer, nearer views: more local, but noisier, since a few good or bad views move it. Growing
# $K$ goes the other way: $\tau$ drifts towards the scene-wide mean + std printed in the first
# cell, and at $K$ = the bank's size it is exactly that. The beat rate moves less than $\tau$
# does: mean + std cuts off roughly the top sixth of whatever the region holds. With $K = 2$
# the beat rate is essentially zero. `beat_rate` tests each bank view against the region of its
# own position, and that region contains the view itself; with two scores $a$ and $b$, mean +
# population std is $(a+b)/2 + |a-b|/2 = \max(a, b)$, so a view can at best tie $\tau$, and a
# tie fails (the test is strict; only floating-point rounding can let a rare view through).
# That is an extreme case of a real effect: the view under test is part of its own region,
# which raises $\tau$ a little, and more so the smaller $K$ is.
#
# </details>
