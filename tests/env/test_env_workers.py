"""Env workers: a training run's environments split over worker processes or Ray actors
(``autophoto train --env-workers W [--ray]``).

The tiny task (two environments, one rollout of 16 steps and one PPO update) trained with its
environments in this process is the reference: one env worker is that very run, bit for bit; two
worker processes, or two Ray actors on a Ray instance started for the run, see the same rewards
step by step and learn the same weights; a worker killed mid-rollout is replaced and the run
goes on; nothing is left running afterwards.
"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import sys
import time

import numpy as np
import psutil
import pytest
import torch
from conftest import cli_error

from autophoto.agents import ppo
from autophoto.agents.ppo import AgentConfig
from autophoto.env.workers import Placement, WorkerVecEnv, lost_episode
from autophoto.errors import EnvWorkerError

SCENES = (("apartments", 1000), ("apartments", 1001))
KILL_AT = 24  # the step after which a worker is killed: the 8th of the second rollout's 16


def _cfg(**kw):
    from autophoto.env.config import EnvConfig

    base = dict(preset="test", total_steps=32, n_envs=2, n_steps=16, n_minibatches=2, n_epochs=1, milestones=(),
                checkpoint_minutes=60.0, env=EnvConfig(scenes=SCENES, bank_size=60, size=32, max_actions=12))
    base.update(kw)
    return AgentConfig(**base)


def _train(cfg, out, scorer, bank_dir, monkeypatch, hook=None, placement=None):
    """Train ``cfg`` into ``out``; ``(model, state, steps, updates)``: each step's (rewards, dones,
    worker_restarted of each env) as the callback saw it, and the weights and zeta at the start of
    each rollout after the first (after each update); ``hook(callback, step)`` after each step."""
    steps, updates = [], []

    class Recording(ppo.TrainCallback):
        def _on_step(self):
            steps.append((self.locals["rewards"].copy(), self.locals["dones"].copy(),
                          [i.get("worker_restarted") for i in self.locals["infos"]]))
            if hook is not None:
                hook(self, len(steps))
            return super()._on_step()

        def _on_rollout_start(self):
            if steps:
                updates.append((_weights(self.model), int(self.zeta.value)))
            return super()._on_rollout_start()

    monkeypatch.setattr(ppo, "TrainCallback", Recording)
    model, state = ppo.train(cfg, out, scorer=scorer, bank_cache=bank_dir, device="cpu", progress=False,
                             placement=placement)
    return model, state, steps, updates


def _weights(model) -> dict:
    return {k: v.detach().clone() for k, v in model.policy.state_dict().items()}


def _curve(out) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_minutes"} for r in ppo.read_progress(out)]


def _children() -> set[int]:
    """This process's descendants, less the standard library's resource tracker (which multiprocessing
    keeps for the life of this process)."""
    out = set()
    for p in psutil.Process().children(recursive=True):
        try:
            if "resource_tracker" not in " ".join(p.cmdline()):
                out.add(p.pid)
        except psutil.NoSuchProcess:
            pass
    return out


def _settled(before: set[int], timeout: float = 20.0) -> set[int]:
    """The children of this process that were not there ``before`` and still run after ``timeout`` s."""
    t0 = time.monotonic()
    while True:
        left = set()
        for pid in _children() - before:
            try:
                if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                    left.add(pid)
            except psutil.NoSuchProcess:
                pass
        if not left or time.monotonic() - t0 > timeout:
            return left
        time.sleep(0.2)


def _loopback(ip: str) -> bool:
    import ipaddress

    a = ipaddress.ip_address(ip)
    return a.is_loopback or bool(getattr(a, "ipv4_mapped", None) and a.ipv4_mapped.is_loopback)


def _kill_worker(k: int):
    def hook(cb, step):
        if step == KILL_AT:
            os.kill(cb.model.get_env().venv.pids[k], signal.SIGKILL)
    return hook


@pytest.fixture(scope="module")
def one_process(scorer, bank_dir, tmp_path_factory):
    """The reference: the tiny run with its environments in this process (no env_workers given)."""
    mp = pytest.MonkeyPatch()
    out = tmp_path_factory.mktemp("one") / "run"
    try:
        model, state, steps, _ = _train(_cfg(), out, scorer, bank_dir, mp)
    finally:
        mp.undo()
    return {"weights": _weights(model), "state": state, "steps": steps, "curve": _curve(out),
            "config": (out / "config.json").read_text()}


# -- inputs, checked before any work ----------------------------------------------------------------
def test_env_workers_must_split_the_environments_evenly():
    with pytest.raises(ValueError, match=r"8 environments do not split evenly over 3 env workers: give "
                                         r"--env-workers one of 1, 2, 4, 8"):
        AgentConfig(env_workers=3)
    with pytest.raises(ValueError, match="env workers"):
        AgentConfig(env_workers=16)  # more workers than environments
    with pytest.raises(ValueError, match="env_workers must be an integer >= 1"):
        AgentConfig(env_workers=0)
    with pytest.raises(ValueError, match="give --ray"):
        Placement(gpus=1.0)  # GPUs are declared to Ray only
    with pytest.raises(ValueError, match="worker cpus"):
        Placement(cpus=0)
    # the count of env workers is where the run runs, not what it is (a resumed run may change it)
    assert AgentConfig().to_json()["env_workers"] == 1
    two = AgentConfig(env_workers=2)
    assert two.to_json()["env_workers"] == 2 and AgentConfig.from_json(two.to_json()) == two


def test_ray_not_installed_says_how_to_install_it(monkeypatch, capsys, tmp_path):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a))
    with pytest.raises(EnvWorkerError, match=r"Ray is not installed: pip install 'autophoto\[ray\]'"):
        Placement(ray="local").check()
    err = cli_error(["train", "--out", str(tmp_path / "run"), "--ray", "local"], capsys, one_line=True)
    assert "pip install 'autophoto[ray]'" in err
    assert not (tmp_path / "run").exists()  # refused before the run folder was made
    err = cli_error(["train", "--out", str(tmp_path / "run"), "--ray"], capsys, one_line=True)
    assert "`--ray local`" in err and "address" in err


def test_the_cli_passes_env_workers_and_placement(monkeypatch, capsys, tmp_path):
    from autophoto import cli

    calls = []

    def fake_train(cfg, out, **kw):
        calls.append((cfg, kw["placement"]))
        raise SystemExit(0)

    monkeypatch.setattr(ppo, "train", fake_train)
    for argv in ([], ["--env-workers", "1"], ["--env-workers", "2"], ["--env-workers", "4", "--ray", "local"],
                 ["--env-workers", "2", "--ray", "10.0.0.5:6379", "--worker-cpus", "3", "--worker-gpus", "0.5"]):
        with pytest.raises(SystemExit):
            cli.main(["train", "--out", str(tmp_path / "run"), *argv])
    (default, p0), (one, p1), (two, p2), (four, p4), (remote, pr) = calls
    assert one == default and one.to_json() == default.to_json() and p0 is None and p1 is None  # today's run
    assert two.env_workers == 2 and p2 is None  # processes, as placed by default
    assert four.env_workers == 4 and p4 == Placement(ray="local")
    assert pr == Placement(ray="10.0.0.5:6379", cpus=3, gpus=0.5)
    assert "split evenly" in cli_error(["train", "--out", str(tmp_path / "r"), "--env-workers", "3"], capsys)
    assert "give --ray" in cli_error(["train", "--out", str(tmp_path / "r"), "--worker-gpus", "1"], capsys)


def test_a_lost_episode_ends_as_a_truncation_judged_on_its_last_view():
    obs = np.arange(4, dtype=np.float32)
    last = {"scene": "apartments/3", "start_score": 0.2, "score": 0.5, "tau": 0.4, "steps": 7, "collisions": 1,
            "pose": (1.0, 2.0, 30)}
    info = lost_episode(last, obs, "env worker 1 died")
    assert info["TimeLimit.truncated"] and info["worker_restarted"] == "env worker 1 died"
    assert info["success"] and info["better_than_init"] and (info["steps"], info["collisions"]) == (7, 1)
    assert np.array_equal(info["terminal_observation"], obs) and info["terminal_observation"] is not obs
    assert not lost_episode({**last, "score": 0.3}, obs, "x")["success"]


# -- training runs --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_one_env_worker_is_todays_run_bit_for_bit(one_process, scorer, bank_dir, tmp_path, monkeypatch):
    out = tmp_path / "run"
    env = ppo.make_env(_cfg(env_workers=1), scorer=scorer, bank_cache=bank_dir)
    assert type(env.venv).__name__ == "BatchedAutoPhotoVecEnv"  # the same env in this process
    env.close()
    model, state, steps, _ = _train(_cfg(env_workers=1), out, scorer, bank_dir, monkeypatch)
    ref = one_process["weights"]
    assert all(torch.equal(v, ref[k]) for k, v in _weights(model).items())
    assert _curve(out) == one_process["curve"] and state["zeta"] == one_process["state"]["zeta"]
    assert (out / "config.json").read_text() == one_process["config"]


def _check_learns_as_one_process(steps, updates, one_process) -> None:
    """The first rollout's steps and the update after it are the reference run's."""
    assert len(one_process["steps"]) == 16 and len(steps) >= 16
    for (r, d, _), (r1, d1, _) in zip(steps[:16], one_process["steps"]):
        assert np.array_equal(d, d1) and np.allclose(r, r1, atol=1e-5)  # the same episodes
    weights, zeta = updates[0]
    ref = one_process["weights"]
    assert all(torch.allclose(v, ref[k], atol=1e-5) for k, v in weights.items())  # the same update
    assert zeta == one_process["state"]["zeta"]  # one exploration count, in environment order


def _check_the_kill(steps, why_has: str) -> None:
    """The step after the kill ends worker 1's episode (and only its), no step before it was lost,
    and the run went on to its end."""
    r, d, why = steps[KILL_AT]
    assert d[1] and r[1] == 0.0 and why_has in why[1] and why[0] is None
    assert not any(w for _, _, ws in steps[:KILL_AT] for w in ws)
    assert len(steps) == 32  # the run went on to its end


@pytest.mark.slow
def test_two_worker_processes_learn_as_one_process_does_and_survive_a_kill(one_process, scorer, bank_dir,
                                                                           tmp_path, monkeypatch):
    ray_before = "ray" in sys.modules
    before = _children()
    pids, restarts = [], []

    def hook(cb, step):
        venv = cb.model.get_env().venv
        pids.append(list(venv.pids))
        restarts.append(list(venv.restarts))
        _kill_worker(1)(cb, step)

    with pytest.warns(RuntimeWarning, match="env worker 1 .* died: killed by SIGKILL: replacing it"):
        model, state, steps, updates = _train(_cfg(env_workers=2, total_steps=64), tmp_path / "run", scorer,
                                              bank_dir, monkeypatch, hook)
    _check_learns_as_one_process(steps, updates, one_process)
    assert model.num_timesteps == 64 and (tmp_path / "run" / "final.pt").exists()
    _check_the_kill(steps, "killed by SIGKILL")
    assert pids[KILL_AT][0] == pids[0][0] and pids[KILL_AT][1] != pids[0][1]  # a new process for worker 1 only
    assert restarts[-1] == [0, 1]
    assert json.loads((tmp_path / "run" / "config.json").read_text())["env_workers"] == 2
    assert _settled(before) == set()  # the worker processes ended with the run
    assert ray_before or "ray" not in sys.modules  # without --ray, Ray is not imported


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="Ray is not installed (pip install 'autophoto[ray]'; make test installs it)")
def test_ray_actors_on_a_local_instance_learn_alike_survive_a_kill_and_leave_nothing(one_process, scorer, bank_dir,
                                                                                      tmp_path, monkeypatch):
    def ray_procs() -> set[int]:
        out = set()
        for p in psutil.process_iter(["name", "cmdline"]):
            text = " ".join([p.info["name"] or "", *(p.info["cmdline"] or [])])
            if any(m in text for m in ("raylet", "gcs_server", "ray::", "ray/dashboard", "ray/_private")):
                out.add(p.pid)
        return out

    before, ray_before = _children(), ray_procs()
    listening = []

    def hook(cb, step):
        if step == 2:  # the instance's servers, while it runs
            for pid in _children():
                try:
                    conns = psutil.Process(pid).net_connections(kind="inet")
                except (psutil.NoSuchProcess, psutil.AccessDenied):
                    continue
                listening.extend(c.laddr.ip for c in conns if c.status == psutil.CONN_LISTEN)
        _kill_worker(1)(cb, step)

    with pytest.warns(RuntimeWarning, match=r"env worker 1 \(Ray actor, pid \d+\) died"):
        model, state, steps, updates = _train(_cfg(env_workers=2, total_steps=64), tmp_path / "run", scorer,
                                              bank_dir, monkeypatch, hook, placement=Placement(ray="local"))
    _check_learns_as_one_process(steps, updates, one_process)
    assert model.num_timesteps == 64
    _check_the_kill(steps, "Ray actor")
    assert listening and all(_loopback(ip) for ip in listening), listening  # every port on the loopback
    import ray

    assert not ray.is_initialized()  # the instance started for the run stopped with it
    assert _settled(before) == set()
    t0 = time.monotonic()
    while ray_procs() - ray_before and time.monotonic() - t0 < 20:
        time.sleep(0.5)
    assert ray_procs() - ray_before == set()


def test_worker_vec_env_refuses_an_uneven_split_before_starting_anything():
    before = _children()
    with pytest.raises(ValueError, match="split evenly"):
        WorkerVecEnv(3, 2)
    assert _children() - before == set()


# -- autophoto bench train --env-workers / --learner-only ----------------------------------------------
def test_bench_train_env_workers_checks_the_split_and_prints_ratios(tmp_path):
    from autophoto.bench import bench_train, format_train

    with pytest.raises(ValueError, match="8 environments do not split evenly over 3 env workers"):
        bench_train(env_workers=(1, 3), threads=2, bank_cache=tmp_path)
    assert not list(tmp_path.iterdir())  # refused before any bank was built
    rows = [{"env_workers": 1, "worker_threads": 2, "steps_per_s": 60.0, "ratio": 1.0},
            {"env_workers": 2, "worker_threads": 1, "steps_per_s": 96.0, "ratio": 1.6}]
    table = format_train(rows)
    assert "| 1 | all in the learner | 60.0 | 1.00x |" in table and "| 2 | 1 per worker | 96.0 | 1.60x |" in table


@pytest.mark.slow
def test_bench_learner_times_the_learner_on_free_environments():
    from autophoto.bench import bench_learner

    before = torch.get_num_threads()
    r = bench_learner(steps=64, threads=1, overrides={"n_envs": 2, "n_steps": 16, "n_minibatches": 2, "n_epochs": 1})
    assert r["iteration_steps"] == 32 and r["steps"] == 64 and r["threads"] == 1
    assert r["steps_per_s"] > 0 and r["iteration_s"] == pytest.approx(32 / r["steps_per_s"])
    assert torch.get_num_threads() == before  # the caller's setting is restored


def test_a_failed_ray_start_leaves_none_of_its_processes():
    import subprocess

    from autophoto.env.ray_workers import _end_new_ray_processes

    before = _children()
    sleeper = [sys.executable, "-c", "import time; time.sleep(60)"]
    ray_like = subprocess.Popen([*sleeper, "ray/gcs_server"])
    other = subprocess.Popen([*sleeper, "unrelated"])
    try:
        _end_new_ray_processes(before)
        ray_like.wait(timeout=10)  # ended (killed and reaped)
        assert other.poll() is None  # not Ray's: left alone
    finally:
        other.kill()
        other.wait()
