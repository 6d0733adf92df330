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
# episode. This notebook shows a scene's view bank, $\tau$ for a start pose under the two
# region rules, the reward terms along a scripted episode, the exploration schedule, why
# training re-draws low starts, and the episode replayed in meshcat.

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
for kk in (25, 50, 100, 200):
    if kk <= len(bank):
        print(f"K = {kk:3d}: tau = {threshold(bank, start, k=kk):.3f}")
for r in (1.0, 2.0, 3.0):
    print(f"r = {r} m: tau = {threshold(bank, start, rule='radius', r=r, k=k, fallback='knn'):.3f}")

# %% [markdown]
# A view that captures at once succeeds when it beats $\tau$ at its own position; over the
# bank that share is what a Random baseline scores (the paper: about 13 %).

# %%
print(f"beat tau (K nearest): {100 * beat_rate(bank, k=k):.1f} %, "
      f"(radius 2 m): {100 * beat_rate(bank, rule='radius', k=k):.1f} %")

# %% [markdown]
# ## 2. The reward terms along a scripted episode
# A scripted photographer: turn left in 30-degree steps, step forward twice, then capture.

# %%
from autophoto.env.photo_env import AutoPhotoEnv

env = AutoPhotoEnv(scenes=[("apartments", 1001)], scorer=scorer, bank_size=N_BANK, bank_cache="runs/banks",
                   mode="eval")
obs, info = env.reset(seed=4)
cfg = env.reward_cfg
script = [1, 1, 1, 0, 0, 5, 3]
rows, views, poses = [], [env.render()], [info["start_pose"]]
for a in script:
    phi_prev, zeta, t = env.phi, env.zeta.value, env.t
    obs, r, term, trunc, info = env.step(a)
    terms = cfg.move_terms(phi_prev, env.phi, zeta, t) if a != 3 else {"capture": r}
    rows.append((a, r, terms))
    views.append(env.render())
    poses.append(env.pose)
    if term or trunc:
        break
print(f"tau = {info['tau']:.3f}, final score {info['final_score']:.3f}, success {info['success']}")
for a, r, terms in rows:
    print(a, f"{r:+.3f}", {k_: round(v, 3) for k_, v in terms.items()})
figures.filmstrip(views, ["start"] + [f"a={a}  r={r:+.2f}" for a, r, _ in rows], ncols=8, tile=1.7)
plt.show()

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
from autophoto.viz.scene3d import show_scene

os.makedirs("out", exist_ok=True)
with mv.open_visualizer() as session:
    show_scene(session.vis, scene)
    mv.show_trajectory(session.vis, poses, views=[views[-1]])
    mv.animate_trajectory(session.vis, poses, views=views, fps=2)
    html = mv.save_html(session.vis, "out/03_episode.html")
    inline = session.vis.render_static(height=420)
env.close()
train_env.close()
print(html)
inline
