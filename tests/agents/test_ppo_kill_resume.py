"""PPO training SIGKILLed at three random moments and resumed each time (issue 11 item 7):
it finishes, loses at most one checkpoint interval each time, and ends with the same counters
(steps, PPO updates, milestone copies) as an uninterrupted run. The weights themselves differ:
a resumed run restarts its environments' episodes (SB3 resets the env in ``learn``), so it is
the same run statistically, not bitwise."""

from __future__ import annotations

import csv
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from autophoto.agents import network

ROLLOUT = 2 * 16  # n_envs x n_steps: the checkpoint interval with checkpoint_minutes = 0
TOTAL = 20 * ROLLOUT

CHILD = textwrap.dedent("""
    import sys
    import torch
    from autophoto.aesthetics.model import ModelPreset, Scorer, make_model
    from autophoto.agents import ppo
    from autophoto.env.config import EnvConfig

    out, cache = sys.argv[1], sys.argv[2]
    torch.manual_seed(0)
    scorer = Scorer(make_model(ModelPreset("tiny", 8, 32)))
    cfg = ppo.AgentConfig(preset="test", total_steps={total}, n_envs=2, n_steps=16, n_minibatches=2, n_epochs=1,
                          env=EnvConfig(scenes=(("apartments", 1000),), bank_size=60, size=32, max_actions=12),
                          milestones=({m1}, {m2}), checkpoint_minutes=0.0)
    ppo.train(cfg, out, resume=True, scorer=scorer, bank_cache=cache, device="cpu", progress=False)
""").format(total=TOTAL, m1=5 * ROLLOUT, m2=15 * ROLLOUT)


def _logged_steps(out: Path) -> int:
    """The last step count the training log reached (0: none yet)."""
    f = out / "progress.csv"
    if not f.exists():
        return 0
    try:
        rows = list(csv.DictReader(f.open()))
    except (OSError, csv.Error):
        return 0
    vals = [int(float(r["time/total_timesteps"])) for r in rows if r.get("time/total_timesteps")]
    return max(vals, default=0)


def _start(script: Path, out: Path, cache: Path) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, str(script), str(out), str(cache)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _finish(proc: subprocess.Popen) -> None:
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err.decode()[-2000:]


def _counters(out: Path) -> dict:
    import json

    ck = network.read_checkpoint(out / "final.pt")
    state = json.loads(ck["counters"]["state_json"])
    return {"steps": ck["counters"]["num_timesteps"], "updates": ck["counters"]["n_updates"],
            "milestones": state["milestones_saved"],
            "files": sorted(p.name for p in (out / "checkpoints").iterdir() if not p.name.startswith("."))}


@pytest.mark.slow
def test_training_killed_three_times_resumes_and_finishes(tmp_path):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    cache = tmp_path / "banks"
    ref = tmp_path / "uninterrupted"
    _finish(_start(script, ref, cache))  # also builds the view bank once

    out = tmp_path / "killed"
    rnd = random.Random(11)
    resumed_from = 0
    for part in range(3):
        proc = _start(script, out, cache)
        deadline = time.monotonic() + 300
        # wait until this part has trained past where it started (its own log: a resumed part
        # first moves the killed part's progress.csv aside), then a random moment more
        while (len(list(out.glob("progress.part*.csv"))) < part
               or _logged_steps(out) < resumed_from + ROLLOUT) and proc.poll() is None:
            assert time.monotonic() < deadline, "training made no progress"
            time.sleep(0.05)
        time.sleep(rnd.uniform(0.0, 1.0))
        assert proc.poll() is None, "the run finished before it could be killed: raise TOTAL"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        reached = _logged_steps(out)
        ck = network.read_checkpoint(out / "checkpoints" / "latest.pt")  # intact despite the kill
        saved = int(ck["counters"]["num_timesteps"])
        assert reached - ROLLOUT <= saved <= reached + ROLLOUT, (saved, reached)  # at most one interval lost
        assert saved >= resumed_from
        resumed_from = saved
    _finish(_start(script, out, cache))
    got, want = _counters(out), _counters(ref)
    assert got == want and got["steps"] >= TOTAL
    # the learning curve covers the whole run across its four parts
    from autophoto.agents.ppo import read_progress

    steps = [r["steps"] for r in read_progress(out)]
    assert steps[0] <= 2 * ROLLOUT and steps[-1] >= TOTAL and len(list(out.glob("progress.part*.csv"))) == 3
