# %% [markdown]
# # 04 · Training the photographer: PPO with an LSTM
#
# The agent sees only the aesthetic model's features of its current view and chooses one of
# nine actions. The features are the average-pooled outputs of the four ResNet stages,
# concatenated (Sec. 6.2): 480 numbers for the shipped `cpu` model, whose width-32 ResNet18 has
# stages of 32, 64, 128 and 256 channels (the paper's width-64 network gives
# 64 + 128 + 256 + 512 = 960). It has to remember where it has been (a single view does not say
# what lies behind the camera, nor how good the views around it are), so the policy is
# recurrent. The paper describes an MLP with an LSTM layer as the common backbone of actor and
# critic, trained with stable-baselines' PPO at its default hyper-parameters (Sec. 6.2); the
# layer sizes below are those of the authors' public code (stable-baselines on TensorFlow), tanh
# activations throughout:
#
# $$\text{features} \xrightarrow{\text{FC }512} \xrightarrow{\text{LSTM }256}
#   \xrightarrow{\text{FC }256} \xrightarrow{\text{FC }256}
#   \begin{cases}\text{FC }128 \to \pi(a\mid h_t) & \text{(9 logits)}\\
#                \text{FC }128 \to V(h_t) & \text{(value)}\end{cases}$$
#
# trained with PPO (clipped surrogate, GAE), 8 environments, the library defaults of the
# authors' time. Set `AUTOPHOTO_QUICK=1` for a fast run (what `make test` does).
#
# **What you will learn:**
#
# 1. how the policy network is built, and why it needs memory;
# 2. PPO's clipped objective and generalised advantage estimation (GAE), as formulas and as
#    plots of a short training run (its KL, clip fraction and entropy);
# 3. how to train, checkpoint and resume a run;
# 4. what the shipped agent does on unseen homes, step by step and in meshcat;
# 5. GAE computed by hand on one of its episodes and checked against SB3's own code, and why
#    the critic's value at a start is far above the $\pm 1$ of CAPTURE;
# 6. why the agent mostly turns on the spot.
#
# | symbol | meaning |
# |:---|:---|
# | $h_t$ | the LSTM's state after the views up to step $t$ (what the policy knows) |
# | $a_t$, $r_t$ | the action taken at step $t$ and the reward it earned |
# | $\pi_\theta(a \mid h_t)$ | the policy: the probability of action $a$, with parameters $\theta$ |
# | $V(h_t)$ | the critic: its estimate of the discounted return still to come |
# | $\rho_t(\theta)$ | the probability ratio $\pi_\theta(a_t \mid h_t) / \pi_{\theta_\text{old}}(a_t \mid h_t)$ |
# | $\epsilon$ | PPO's clip range (`clip_range`, 0.2) |
# | $\delta_t$, $\hat A_t$, $\hat R_t$ | the TD error, the GAE advantage and the return target |
# | $\gamma$, $\lambda$ | the discount (0.99) and GAE's bias-variance trade-off (0.95) |
# | $c_v$, $c_e$ | the weights of the value loss (`vf_coef`) and of the entropy bonus (`ent_coef`) |
# | $H(\pi)$ | the entropy of the policy's nine-way distribution, in nats ($\ln 9 \approx 2.2$ at most) |
# | $\phi(s)$, $\tau$ | the aesthetic score of a view and the success threshold (notebooks 01 and 03) |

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
small = ppo.preset("cpu", n_envs=2, n_steps=32, n_minibatches=2, n_epochs=2, total_steps=512 if QUICK else 8192,
                   checkpoint_minutes=1.0, milestones=(),
                   env={"bank_size": 300 if QUICK else 2000, "scenes": (("apartments", 0), ("apartments", 1))})
env = ppo.make_env(small, scorer=scorer, bank_cache="runs/banks")
model = ppo.make_model(small, env, device="cpu")
print(model.policy)
print(f"{sum(p.numel() for p in model.policy.parameters()):,} parameters")
env.close()

# %% [markdown]
# ### Why a recurrent policy
#
# The success test compares the captured view with $\tau$, the mean + std of the views *around
# the start* (notebook 03), and $\tau$ is not in the observation. A single view tells the agent
# what that view scores: $\phi$ is a linear head on the pooled last stage, which is the last 256
# of the 480 numbers, so the score can be read off the observation. It does not tell the agent
# whether that score is good *here*: the same score can be far above $\tau$ in a dim loft and
# below it in a bright apartment. To know when to stop, the agent has to remember what it has
# seen since the start, in effect estimating the local level and spread of the scores from its
# own views, and capture when the current view stands out. Memory also tells it which headings
# it has already tried; Sec. 4 notes that a memoryless agent "might re-explore regions with low
# aesthetics, and potentially lead to a non-terminating loop". In the paper's ablation
# (Table III, Sec. 7.5) the policy without the LSTM succeeds in 62.7 / 55.4 % of episodes
# (Gibson / Replica), against 81.7 / 77.8 % with it.
#
# ### The objective: PPO's clipped surrogate and GAE
#
# Let $\pi_\theta(a \mid h_t)$ be the policy given the LSTM state $h_t$, and $V(h_t)$ the critic.
# Each PPO iteration collects a rollout of 128 steps in each of the 8 environments with the
# current parameters $\theta_\text{old}$, then reuses it for 4 epochs of minibatch updates. With
# the probability ratio $\rho_t(\theta) = \pi_\theta(a_t \mid h_t) / \pi_{\theta_\text{old}}(a_t \mid h_t)$
# (Schulman et al. 2017 write $r_t(\theta)$; here $r_t$ is the reward) the clipped objective is
#
# $$L^\text{CLIP}(\theta) = \hat{\mathbb{E}}_t\Big[\min\big(\rho_t(\theta)\,\hat A_t,\;
#   \mathrm{clip}(\rho_t(\theta), 1-\epsilon, 1+\epsilon)\,\hat A_t\big)\Big],\qquad \epsilon = 0.2 .$$
#
# Why the clip: the rollout was collected by the old policy, and its advantage estimates
# $\hat A_t$ only hold near it. Maximising $\rho_t \hat A_t$ alone would keep raising the
# probability of a good action over the 4 epochs, far past what the data support. The minimum
# with the clipped term removes any gain from moving $\rho_t$ above $1 + \epsilon$ when
# $\hat A_t > 0$ (or below $1 - \epsilon$ when $\hat A_t < 0$), while keeping the full loss of
# an update that went the wrong way: a cheap trust region.
#
# The advantages come from generalised advantage estimation (GAE):
#
# $$\delta_t = r_t + \gamma V(h_{t+1}) - V(h_t),\qquad
#   \hat A_t^\text{GAE} = \sum_{l \ge 0} (\gamma\lambda)^l\,\delta_{t+l},$$
#
# with $V = 0$ after an episode's last step and the sum cut at the end of the rollout (where
# $V$ bootstraps the rest). $\lambda$ trades bias against variance: $\lambda = 0$ is the
# one-step TD error (little variance, but only as good as $V$), $\lambda = 1$ the Monte-Carlo
# return minus $V$ (unbiased, noisy). With $\gamma = 0.99$ and $\lambda = 0.95$ the weights
# $(\gamma\lambda)^l = 0.9405^l$ fall to $1/e$ after about $1/(1-\gamma\lambda) \approx 17$
# steps, the order of the paper's median episode of 16 steps, so the CAPTURE reward reaches
# back over the moves that led to it. Discounting alone hardly hurries the agent
# ($0.99^{20} \approx 0.82$); the time penalty does (notebook 03).
#
# SB3 minimises
#
# $$-L^\text{CLIP}(\theta) + c_v\,\hat{\mathbb{E}}_t\big[(V(h_t) - \hat R_t)^2\big] -
#   c_e\,\hat{\mathbb{E}}_t\big[H(\pi_\theta(\cdot \mid h_t))\big]$$
#
# with the return target $\hat R_t = \hat A_t + V_{\theta_\text{old}}(h_t)$, $c_v = 0.5$ and
# $c_e = 0.01$. The entropy bonus keeps the nine-way policy from collapsing onto one action before its advantages mean
# anything. The values are stable-baselines' defaults of the authors' time, which the paper says
# it kept ("default hyper parameters", Sec. 6.2); `autophoto/agents/ppo.py` sets them, and the
# shipped agent's card records them (`config`):
# $\gamma$ 0.99, $\lambda$ 0.95, clip 0.2, entropy 0.01, value 0.5, learning rate 2.5e-4,
# gradient norm 0.5, 128 steps, 4 epochs. One change: the `cpu` recipe splits each rollout into
# 2 minibatches of 512 instead of the authors' 8 of 128, because the update is much faster that
# way on our CPU (the comment on `PRESETS` in `ppo.py`).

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

m1, s1 = ppo.train(replace(small, total_steps=small.total_steps // 2), out, scorer=scorer, progress=False)
m2, s2 = ppo.train(small, out, resume=True, scorer=scorer, progress=False)  # (`autophoto train` shows a progress bar)
print(f"first run stopped at {s1['num_timesteps']} steps, the resumed run reached {s2['num_timesteps']} "
      f"(zeta {s1['zeta']} -> {s2['zeta']}), {s2['wall_s']:.0f} s in all")
rows = ppo.read_progress(out)
print(f"{len(rows)} PPO iterations logged; last: {rows[-1]}")

# %% [markdown]
# What the clip does, drawn: the per-sample objective $\min(\rho \hat A,\ \mathrm{clip}(\rho,
# 1-\epsilon, 1+\epsilon)\hat A)$ against the ratio $\rho$ (dotted: $\rho \hat A$ without the
# clip), and SB3's own diagnostics of the run above, logged after every PPO update: the approximate
# KL divergence between the old and the new policy, the share of samples whose ratio was clipped,
# and the entropy loss (SB3 logs minus the policy's mean entropy, so it rises as the policy grows
# surer of its actions). A KL that stays small and a clip fraction well below one half say the
# updates stayed inside the region the clip allows.

# %%
import numpy as np

from autophoto.agents.advantages import clipped_surrogate

eps = ppo.PRESETS["cpu"].clip_range
fig, axes = plt.subplots(1, 4, figsize=(15, 3.2))
ratio = np.linspace(0.4, 1.8, 281)
for a_hat, colour in ((1.0, "C0"), (-1.0, "C3")):
    axes[0].plot(ratio, clipped_surrogate(ratio, a_hat, eps), colour, label=f"A = {a_hat:+.0f}")
    axes[0].plot(ratio, ratio * a_hat, colour, ls=":", lw=1)
axes[0].axvspan(1 - eps, 1 + eps, color="0.9")
axes[0].set(xlabel="ratio rho", ylabel="clipped objective", title=f"the clip (epsilon = {eps})")
axes[0].legend(fontsize=8)
for ax, key, title in zip(axes[1:], ("approx_kl", "clip_fraction", "entropy_loss"),
                          ("approximate KL", "clip fraction", "entropy loss (minus the entropy)")):
    pts = [(r["steps"], r[key]) for r in rows if key in r]
    if pts:
        ax.plot(*zip(*pts), "o-", ms=3)
    ax.set(xlabel="steps", title=title)
fig.tight_layout()
plt.show()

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
# The episode as the camera saw it, and what the policy thought at every step: the
# probability of each action (the outlined square is the one it took; this agent samples), the
# aesthetic score of the view and the critic's value $V(h_t)$, its estimate of the return still
# to come. Replaying the views through the policy gives the episode's own numbers, because the
# LSTM's memory depends only on what it has seen.

# %%
from autophoto.runtime.photographer import policy_trace
from autophoto.viz.evaluation import policy_trace_figure
from autophoto.viz.video import caption_frames, write_video
from autophoto.viz.video import inline as inline_video

trace = policy_trace(agent, scorer, rec["views"])
taken = [s["action"] for s in rec["steps"][1:len(rec["views"]) + 1]]
policy_trace_figure(trace, actions=taken, title=f"{ev.scene.name}: the policy along the episode")
plt.show()
inline_video(write_video(caption_frames(rec["views"], caps), "out/04_episode"))

# %% [markdown]
# ### GAE on this episode, computed by hand and by SB3
# The trace holds the critic's value $V(h_t)$ at every decision, and the env recorded each
# decision's reward $r_t$. That is all §1's formulas need, so here are the TD errors $\delta_t$ and
# the advantages $\hat A_t$ of this very episode, twice: written out with numpy
# (`autophoto.agents.advantages.gae`, one line per formula) and by SB3's own code (the same
# numbers put into its `RolloutBuffer`, whose `compute_returns_and_advantage` RecurrentPPO runs
# after every rollout: `sb3_gae`). The episode ends with CAPTURE, so nothing is bootstrapped
# after its last step.

# %%
import numpy as np
from IPython.display import Markdown, display

from autophoto.agents.advantages import gae, sb3_gae, td_errors

gamma, lam = ppo.PRESETS["cpu"].gamma, ppo.PRESETS["cpu"].gae_lambda
rewards = np.array([s["reward"] for s in rec["steps"][1:]])
values = trace["value"][:len(rewards)]
rewards = rewards[:len(values)]
delta = td_errors(rewards, values, gamma=gamma)
adv, ret = gae(rewards, values, gamma=gamma, lam=lam)
adv_sb3, ret_sb3 = sb3_gae(rewards, values, gamma=gamma, lam=lam)
gap = float(np.max(np.abs(adv - adv_sb3)))
print(f"gamma {gamma}, lambda {lam}: {len(rewards)} decisions; largest |A by hand - A by SB3| = {gap:.1e}")
lines = ["| t | action | r_t | V(h_t) | delta_t | A_t (by hand) | A_t (SB3) | R_t |", "|---:|:---|---:|---:|---:|---:|---:|---:|"]
for t in range(len(rewards)):
    a = rec["steps"][t + 1]["action"]
    lines.append(f"| {t} | {ACTION_NAMES[a]} | {rewards[t]:+.3f} | {values[t]:.3f} | {delta[t]:+.3f} | "
                 f"{adv[t]:+.3f} | {adv_sb3[t]:+.3f} | {ret[t]:.3f} |")
display(Markdown("\n".join(lines)))

# %% [markdown]
# What the critic's value at the start stands for. CAPTURE pays only $\pm 1$, yet $V(h_0)$ can
# be well above 1, because it estimates the whole return of the episode, and the moves' score
# differences telescope. For an episode of $T$ moves and a CAPTURE, with $t$ counting moves,
#
# $$\sum_{t=0}^{T-1} \big[\phi(s_{t+1}) - \phi(s_t)\big] = \phi(s_T) - \phi(s_0),
#   \qquad
#   \sum_t r_t = \underbrace{\phi(s_T) - \phi(s_0)}_{\text{score gain}}
#   + \sum_{t=0}^{T-1}\big(0.1 \cdot 0.9999^{\zeta_t} - 0.005\,t\big) \pm 1 ,$$
#
# so a value at the start is an estimate of how much the score will still rise, plus the
# exploration bonuses the moves will collect, less their time penalties, plus what the capture
# will pay; $\gamma = 0.99$ shrinks that little over an episode of a few tens of steps. The next
# cell splits this episode's return that way and sets it beside $V(h_0)$. One episode is one
# draw of what $V(h_0)$ averages over, so the two agree only roughly.

# %%
gain = rec["steps"][-1]["score"] - rec["steps"][0]["score"]  # CAPTURE does not move: its view is the last move's
capture_r = rewards[-1]
other = float(rewards.sum() - capture_r - gain)
discounted = float(sum(gamma**t * r for t, r in enumerate(rewards)))
print(f"V(h_0) = {values[0]:.2f}; this episode's discounted return = {discounted:.2f} "
      f"(undiscounted {rewards.sum():.2f} = score gain {gain:+.2f} + exploration and time terms {other:+.2f} "
      f"+ CAPTURE {capture_r:+.0f})")

# %% [markdown]
# ## 5. The episode in meshcat
# Ceilings hidden; the yellow camera replays the path and carries the view it saw.

# %%
from autophoto.viz import meshcat_viz as mv
from autophoto.viz.scene3d import show_episode

poses = [Pose(*s["pose"]) for s in rec["steps"]]
views = list(rec["views"]) + [rec["views"][-1]] * (len(poses) - len(rec["views"]))
with mv.open_visualizer() as session:
    show_episode(session.vis, ev.scene, poses, views, fps=2)  # opens above and behind the path
    html = mv.save_html(session.vis, "out/04_episode.html")
    inline = session.vis.render_static(height=420)
ev.close()
print("standalone replay:", html)
inline

# %% [markdown]
# ## 6. What the shipped agent does, and why
#
# The histogram at the end of this section counts the shipped agent's actions in validation
# homes, and its cell prints their shares: most are right turns (-10, -30 and -90 degrees), a
# few are backward steps, forward steps are rare, and one an episode is CAPTURE.
# It mostly turns on the spot, sometimes steps back, and then captures. It is not the walking
# photographer one might picture, but given the reward it is a sensible strategy.
#
# * **The threshold is local.** $\tau$ summarises the bank views near the start, taken at
#   random headings. Standing still, most of the variation of $\phi$ comes from where the camera
#   points (a wall close-up against a view across the room), so turning on the spot samples
#   nearly the same distribution that $\tau$ summarises, and the best of a handful of headings
#   is likely to beat mean + std. As an illustration: if headings were independent normal
#   draws, the best of $n$ would beat $\mu + \sigma$ with probability $1 - 0.841^n$, i.e. 0.65
#   for $n = 6$ and 0.87 for $n = 12$ (neighbouring headings are not independent, so this is
#   only a guide).
# * **Turning is the cheapest new view.** A turn never collides, and a 90-degree turn shows an
#   entirely new view for one step of time penalty. A 0.25 m step changes the view much less
#   and may be refused by a wall.
# * **Walking away buys nothing by itself.** The score-difference terms telescope to
#   $\phi(s_T) - \phi(s_0)$, so the path earns nothing; only the final view and the number of
#   moves count. $\tau$ stays that of the start, a distant room may be better or worse, and the
#   time penalty grows with every move.
# * **One direction.** Left and right are symmetric; a policy that always turns the same way
#   passes every heading without repeating one, and that training settled on right rather than
#   left is an accident of the run. Backward steps plausibly serve wall close-ups: stepping back
#   widens the framing of what the camera faces.
#
# Notebook 06 tests both claims on the seven agents of Table III, each trained again with one
# piece removed (its move-mix figure counts every evaluated move): every one of them spins,
# most of their moves being turns, so spinning is what this reward asks for; but some settle on
# left turns and others on right, so the direction is the run's.
#
# The same picture explains why the training homes span every light, from daylight to night:
# an agent trained in bright apartments only learnt to expect their score level, and in
# night-lit lofts, where no heading reaches it, it was forced to capture at the 100-action cap
# in most episodes (`docs/worlds.md`). Question 2 below runs the shipped agent in one.
#
# The actions themselves, counted over episodes of the shipped agent in validation homes
# (`apartments/val`: in no training set and no test split). The agent's actions do not depend
# on $\tau$ (it sees only features), so a quick 300-view bank is enough here.

# %%
from autophoto.evaluation.protocol import start_states
from autophoto.viz.evaluation import action_histogram

val_keys = [("apartments", s) for s in (range(500, 501) if QUICK else range(500, 510))]
acts = []
for key in val_keys:
    sts = start_states(key, 2 if QUICK else 10, seed=0)
    vev = AutoPhotoEnv(scenes=[key], mode="eval", scorer=scorer, start_states=sts, bank_cache="runs/banks",
                       bank_size=300)
    for _ in sts:
        vev.reset()
        acts += [s["action"] for s in run_recorded(agent, vev)["steps"][1:]]
    vev.close()
action_histogram(acts, title=f"the shipped agent: {len(acts)} actions in {len(val_keys)} validation homes")
plt.show()
kinds = {"right turns": ("right10", "right30", "right90"), "left turns": ("left10", "left30", "left90"),
         "backward": ("backward",), "forward": ("forward",), "capture": ("capture",)}
named = [ACTION_NAMES[a] for a in acts]
print(", ".join(f"{kind} {100 * sum(n in names for n in named) / len(named):.1f} %" for kind, names in kinds.items()),
      f"of the {len(named)} actions")

# %% [markdown]
# What would make it walk: a scene-wide threshold (`--env.tau-k 2000`, the bank's size, gives
# the scene mean + std), so that a start in a dull corner can only succeed by going somewhere
# better; a reward for distance or novelty (new code: nothing in the current reward pays for
# ground covered, and the fading exploration bonus pays turns and steps alike); and longer
# episodes or a gentler time penalty (`--env.reward.time-penalty-coef ...`,
# `--env.max-actions ...`), since reaching another room takes tens of moves, which the growing
# penalty makes expensive. The ablations are where each change is to be measured, beside the
# paper's Table III.

# %% [markdown]
# ## Exercises
#
# Each changes something a cell above computed. Think about the result before opening the answer:
# its code, run as a new cell at the end of the notebook (after running the notebook from the
# top), makes the change and prints what the answer discusses.

# %% [markdown]
# **Question 1.** Build the policy network of section 1 again with `"features": "last"` added to
# the `env` of the `ppo.preset(...)` call that makes `small`. How wide is the first layer's input now, and by
# how many parameters does the network shrink?
#
# <details><summary>Answer</summary>
#
# ```python
# n_multi = sum(p.numel() for p in model.policy.parameters())
# last = small.with_env({"features": "last"})  # the same as ppo.preset("cpu", env={..., "features": "last"})
# env = ppo.make_env(last, scorer=scorer, bank_cache="runs/banks")
# model_last = ppo.make_model(last, env, device="cpu")
# env.close()
# n_last = sum(p.numel() for p in model_last.policy.parameters())
# print(model_last.policy.features_extractor)
# print(f"{n_multi:,} parameters with multi-layer features, {n_last:,} with the last stage only: "
#       f"{n_multi - n_last:,} fewer")
# ```
#
# With the default `features="multi"` the printed features extractor starts with
# `Linear(in_features=480, out_features=512)`: the four pooled stages of the cpu model,
# 32 + 64 + 128 + 256. With `"last"` only the last stage remains, 256 numbers. Only that first
# layer sees the observation, so the parameter count falls by $(480 - 256) \times 512 = 114{,}688$.
# This is the paper's "w/o multilayer features" ablation (Table III, Sec. 7.5: 62.3 / 62.1 %
# against 81.7 / 77.8 %): the earlier stages carry lower-level information (colour, edges,
# exposure) that the last stage has pooled away, and the paper credits the mix of "both high
# level and low level information" for the difference.
#
# </details>

# %% [markdown]
# **Question 2.** Run section 4's episodes again with `key = ("lofts", 2006)`, one of the
# night-lit industrial lofts, instead of `("apartments", 1003)`. (The first run builds the
# scene's view bank.) How do the episodes differ?
#
# <details><summary>Answer</summary>
#
# ```python
# def run_episodes(key, n):
#     """Section 4's cell: the shipped agent from the protocol's first ``n`` starts of ``key``."""
#     starts = start_states(key, n, seed=0)
#     ev = AutoPhotoEnv(scenes=[key], mode="eval", scorer=scorer, start_states=starts, bank_cache="runs/banks",
#                       bank_size=300 if QUICK else 2000)
#     out = []
#     for _ in starts:
#         ev.reset()
#         out.append(run_recorded(agent, ev))
#     ev.close()
#     return out
#
#
# lofts_eps = run_episodes(("lofts", 2006), 3)
# for rec in lofts_eps:
#     info = rec["info"]
#     print(f"start {info['start_score']:.3f} -> captured {info['final_score']:.3f}, tau {info['tau']:.3f}, "
#           f"{'success' if info['success'] else 'below tau'} in {info['steps']} actions"
#           + (" (forced at the cap)" if info.get("forced_capture") else ""))
# ```
#
# Expect episodes that end with a capture the agent chose, not one forced at the 100-action cap,
# even though $\tau$ of a night-lit loft is far below that of a bright apartment. The agent was
# trained in homes lit from daylight to night, so its memory has learnt "better than around here"
# rather than one absolute score level; the shipped Table II's breakdown by lighting mood
# (`docs/results/table2.md`) shows how rarely it is forced in each light. An agent trained in
# bright homes only did not manage that (`docs/worlds.md`). Your three episodes are a small
# sample, and the agent samples its actions, so they vary from run to run.
#
# </details>

# %% [markdown]
# **Question 3.** Run section 4's episodes again from ten starts of `("apartments", 1003)`
# instead of three, and count the actions the agent took. Which actions dominate, and why?
#
# <details><summary>Answer</summary>
#
# With Question 2's `run_episodes`:
#
# ```python
# from collections import Counter
#
# ten = run_episodes(("apartments", 1003), 10)
# print(Counter(ACTION_NAMES[s["action"]] for r in ten for s in r["steps"][1:]).most_common())
# ```
#
# Expect mostly right turns (`right10`, `right30`, `right90`), a few backward steps, almost no
# forward steps, and one `capture` an episode (unless the capture was forced at the cap, where
# the last entry is the action the agent chose): the pattern of section 6's histogram of the
# validation homes, whose shares that cell prints. Ten episodes of one scene
# are a small sample, so your shares will differ. The reasons are those of section 6: $\tau$ is
# local, turning is the cheapest way to new views near the start, the telescoping score
# differences pay nothing for the path, and the time penalty grows with every move.
#
# </details>

# %% [markdown]
# **Question 4.** Train section 2's short run again twice, once with `ent_coef=0.1` (ten times
# the entropy bonus) and once with `clip_range=0.05` (a quarter of the clip range), each from
# scratch. Which of SB3's diagnostics move, and which way?
#
# <details><summary>Answer</summary>
#
# The code trains the quick mode's run (512 steps, about a minute each on a 2-core CPU); in
# full mode `small` is 8192 steps, about ten minutes each.
#
# ```python
# from autophoto.agents.advantages import update_diagnostics
#
# runs = {"as in section 2": update_diagnostics(ppo.read_progress(out))}
# for label, change in (("ent_coef 0.1", {"ent_coef": 0.1}), ("clip_range 0.05", {"clip_range": 0.05})):
#     folder = f"{out}_q4_{next(iter(change))}"
#     ppo.train(replace(small, **change), folder, overwrite=True, scorer=scorer, progress=False)
#     runs[label] = update_diagnostics(ppo.read_progress(folder))
# for label, d in runs.items():
#     print(f"{label:>16}: entropy {d['entropy']:.4f} nats, approx KL {d['approx_kl']:.1e}, "
#           f"clip fraction {d['clip_fraction']:.4f} (mean of {d['iterations']} updates)")
# ```
#
# A larger `ent_coef` pays the policy for staying uncertain, so its entropy stays nearer its
# maximum of $\ln 9 \approx 2.20$ nats: the policy turns less decisively towards the actions that
# paid. A smaller `clip_range` narrows the band $[1 - \epsilon, 1 + \epsilon]$, so more samples
# fall outside it (the clip fraction rises) while each update moves the policy less: the
# approximate KL falls, and learning slows. Quick mode's 512 steps are a handful of updates
# from a freshly initialised policy: it has hardly moved (an approximate KL of the order of
# $10^{-4}$, and few or no samples clipped), so the three rows barely differ, and they differ by
# noise as much as by the change. The effects need a run long enough for the policy to grow sure
# of some actions: full mode's 8192 steps begin to show them, and over the 400k steps of the
# `cpu` recipe the entropy bonus decides how long the agent keeps trying other actions than
# right turns.
#
# </details>
