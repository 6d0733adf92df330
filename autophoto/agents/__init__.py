"""Agents: the AutoPhoto PPO-LSTM recipe (sb3-contrib's RecurrentPPO, Sec. 6.2), the paper's
baselines (Random, Rule of Thirds, Greedy, Key Frame; Sec. 7.2) and the imitation-learning
baseline (behaviour cloning of Greedy climbs).

The public names load on first use: ``from autophoto.agents import load_agent, Greedy``.
"""

from .._lazy import exports

__getattr__, __dir__, __all__ = exports(__name__, globals(), {
    "AgentConfig": ".config", "PPOAgent": ".ppo", "load_agent": ".ppo", "preset": ".config", "make_env": ".ppo",
    "RandomAgent": ".baselines", "RuleOfThirds": ".baselines", "Greedy": ".baselines", "KeyFrame": ".baselines",
    "make_baseline": ".baselines",
    "Budget": ".common",
    "ImitationAgent": ".imitation", "ImitationConfig": ".config", "load_policy": ".imitation",
})
