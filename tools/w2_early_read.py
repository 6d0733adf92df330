"""Early read of the world-2 agent (issue 13 item 4): forced-capture and success rates per family
and mood, the world-2 agent's 200k-step milestone against the shipped world-1 agent, on the test
splits in world 2, from the protocol's seeded starts. Small banks (100 views, tau from the 5
nearest: the paper's K/N share): forced captures do not depend on tau at all, success does, so
its success column is not Table II's.

    python tools/w2_early_read.py [EPISODES_PER_SCENE]    (needs runs/w2/agent, see issue 13's note)

writes runs/w2/early/<agent>.json (results), .md (autophoto breakdown --by family,mood).
"""
import json
import sys

from autophoto.aesthetics.model import Scorer, load_weights
from autophoto.agents.ppo import load_agent
from autophoto.env.photo_env import default_scorer
from autophoto.evaluation.breakdown import breakdown, breakdown_markdown
from autophoto.evaluation.protocol import evaluate, save_results, scene_keys

EPS = int(sys.argv[1]) if len(sys.argv) > 1 else 3
out = "runs/w2/early"  # results, checkpoints and tables
runs = {
    "w2-agent-200k": (load_agent("runs/w2/agent/checkpoints/step_200000.pt"),
                      Scorer(load_weights("autophoto/weights/aesthetic-cpu-w2.pt"))),
    "w1-agent-shipped": (load_agent(), default_scorer()),
}
for name, (agent, scorer) in runs.items():
    res = evaluate({"autophoto": agent}, scene_keys(["lofts/test", "apartments/test"]), episodes_per_scene=EPS,
                   scorer=scorer, bank_cache="runs/banks", bank_size=100, env_kwargs={"world": 2, "tau_k": 5},
                   checkpoint=f"{out}/{name}.ck.json", progress=False)
    save_results(res, f"{out}/{name}.json")
    rows = breakdown(res, by="family,mood")
    md = breakdown_markdown(rows)
    open(f"{out}/{name}.md", "w").write(md + "\n")
    print(f"## {name}\n{md}\n", flush=True)
    json.dump(breakdown(res, by="family"), open(f"{out}/{name}.family.json", "w"), indent=1)
