# %% [markdown]
# # 04 · Training the photographer: PPO with an LSTM
#
# The agent sees only the aesthetic model's features of its current view (960 numbers: the
# average-pooled outputs of the four ResNet stages) and chooses one of nine actions. It has to
# remember where it has been (a single view does not say what lies behind the camera), so
# the policy is recurrent. The authors' network (REFERENCE.md):
#
# $$\text{features} \xrightarrow{\text{FC }512} \xrightarrow{\text{LSTM }256}
#   \xrightarrow{\text{FC }256} \xrightarrow{\text{FC }256}
#   \begin{cases}\text{FC }128 \to \pi(a\mid h_t) & \text{(9 logits)}\\
#                \text{FC }128 \to V(h_t) & \text{(value)}\end{cases}$$
#
# trained with PPO (clipped surrogate, GAE), 8 environments, the library defaults of the
# authors' time. This notebook builds the policy, trains it briefly (in quick mode; the full
# `cpu` recipe is `autophoto train --preset cpu`), shows the learning curves of the shipped
# agent, and replays its episodes on unseen scenes, in pictures and in meshcat.

# %%
import json
import os

import matplotlib.pyplot as plt

import autophoto
from autophoto.agents import ppo
from autophoto.env.photo_env import default_scorer
from autophoto.viz.evaluation import agent_learning_curves

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"
scorer = default_scorer()
print("presets:", {k: (v.total_steps, v.n_envs, v.n_steps, v.batch_size) for k, v in ppo.PRESETS.items()},
      "(total steps, envs, n_steps, minibatch)")

# %% [markdown]
# ## 1. The policy network
# sb3-contrib's `RecurrentPPO` holds the LSTM; the FC 512 before it is a features
# extractor; SB3 2.x has no shared layers after the recurrent core, so the two FC 256 layers
# are duplicated per head. Actor and critic share one LSTM (as the authors), and sb3-contrib
# stops the value loss's gradient there (see `autophoto/agents/ppo.py`).

# %%
small = ppo.preset("cpu", n_envs=2, n_steps=32, n_minibatches=2, n_epochs=2, bank_size=300 if QUICK else 2000,
                   scenes=(("apartments", 0), ("apartments", 1)), total_steps=512 if QUICK else 8192,
                   checkpoint_minutes=1.0, milestones=())
env = ppo.make_env(small, scorer=scorer, bank_cache="runs/banks")
model = ppo.make_model(small, env, device="cpu")
print(model.policy)
print(f"{sum(p.numel() for p in model.policy.parameters()):,} parameters")
env.close()

# %% [markdown]
# ## 2. A short training run
# `ppo.train` is what `autophoto train` calls: a progress bar, SB3's CSV log, atomic
# checkpoints at the paper's milestones and every few minutes, and `resume=True` to continue
# an interrupted run. Here: a few hundred steps on two training scenes, then a resume that
# adds more, as a crash-and-continue would.

# %%
import shutil
from dataclasses import replace  # configs are frozen dataclasses: derive the shorter one

out = "runs/nb04_quick" if QUICK else "runs/nb04_short"
shutil.rmtree(out, ignore_errors=True)

m1, s1 = ppo.train(replace(small, total_steps=small.total_steps // 2), out, scorer=scorer, progress=not QUICK)
m2, s2 = ppo.train(small, out, resume=True, scorer=scorer, progress=not QUICK)
print(f"first run stopped at {s1['num_timesteps']} steps, the resumed run reached {s2['num_timesteps']} "
      f"(zeta {s1['zeta']} -> {s2['zeta']}), {s2['wall_s']:.0f} s in all")
rows = ppo.read_progress(out)
print(f"{len(rows)} PPO iterations logged; last: {rows[-1]}")

# %% [markdown]
# ## 3. Learning curves of the shipped agent
# The shipped agent (`autophoto/weights/agent-cpu.pt`: fp16 tensors and a JSON policy spec,
# nothing pickled, so loading it runs no code) was trained by the `cpu` recipe; its
# card holds the command, configuration, wall time, learning curve and the Table II it scored.
# The training success rate counts captures that beat $\tau$ over the last 200 training
# episodes (training starts are re-drawn when they score low, so it is not Table II).

# %%
card = json.loads(ppo.SHIPPED_AGENT.with_suffix(".json").read_text())
print(f"command: {card['command']}\nsteps: {card['steps']:,}, wall time {card['wall_minutes']} min, "
      f"seed {card['seed']}")
fig = agent_learning_curves(card["learning_curve"], title="the shipped agent (cpu recipe)")
plt.show()
agent_learning_curves(rows, title="this notebook's short run")
plt.show()

# %% [markdown]
# ## 4. The trained agent on unseen scenes
# Every episode starts at a seeded start pose of the evaluation protocol (the same starts
# every method gets in notebook 05). The filmstrip shows each step's action and score, and
# the map the path from the start (circle) to the capture (star).

# %%
from autophoto.evaluation.capture import run_recorded
from autophoto.evaluation.protocol import start_states
from autophoto.env.photo_env import AutoPhotoEnv
from autophoto.viz import figures
from autophoto.world.navigation import Pose

agent = ppo.load_agent()
key = ("apartments", 1003)
starts = start_states(key, 3, seed=0)
ev = AutoPhotoEnv(scenes=[key], mode="eval", scorer=scorer, start_states=starts, bank_cache="runs/banks",
                  bank_size=300 if QUICK else 2000)
episodes = []
for _ in starts:
    ev.reset()
    episodes.append(run_recorded(agent, ev))
for rec in episodes:
    info = rec["info"]
    print(f"start {info['start_score']:.3f} -> captured {info['final_score']:.3f}, tau {info['tau']:.3f}, "
          f"{'success' if info['success'] else 'below tau'} in {info['steps']} actions")

# %%
from autophoto.constants import ACTION_NAMES

rec = max(episodes, key=lambda r: len(r["steps"]))
caps = [f"start {rec['steps'][0]['score']:.2f}"] + [
    f"{ACTION_NAMES[s['action']]} {s['score']:.2f}" for s in rec["steps"][1:len(rec["views"])]]
figures.filmstrip(rec["views"], caps, ncols=8, title=f"{ev.scene.name}: one episode, step by step")
plt.show()
fig, ax = plt.subplots(figsize=(6, 6))
figures.topdown_map(ev.scene, ev.nav, path=[Pose(*s["pose"]) for s in rec["steps"]], ax=ax, legend=True)
plt.show()

# %% [markdown]
# ## 5. The episode in meshcat
# Ceilings hidden; the yellow camera replays the path and carries the view it saw.

# %%
from autophoto.viz import meshcat_viz as mv
from autophoto.viz.scene3d import show_scene

poses = [Pose(*s["pose"]) for s in rec["steps"]]
views = list(rec["views"]) + [rec["views"][-1]] * (len(poses) - len(rec["views"]))
with mv.open_visualizer() as session:
    show_scene(session.vis, ev.scene)
    mv.show_trajectory(session.vis, poses, views=[views[-1]])
    mv.animate_trajectory(session.vis, poses, views=views, fps=2)
    html = mv.save_html(session.vis, "out/04_episode.html")
    inline = session.vis.render_static(height=420)
ev.close()
print("standalone replay:", html)
inline
