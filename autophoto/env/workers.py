"""Environment workers: the N environments of a run split over W worker processes or Ray actors.

Each worker holds a :class:`~autophoto.env.vector.BatchedAutoPhotoVecEnv` of N / W environments
with its own renderers, aesthetic model and view cache (rendering and the CNN are the cost of a
step); the learner (the policy, the PPO update) stays in the calling process.
:class:`WorkerVecEnv` is the SB3 ``VecEnv`` over the workers: SB3's ``SubprocVecEnv`` pattern,
with a batched env in each process.

What the workers compute is what the one batched env of N computes:

* seeding: ``seed(s)`` seeds environment i with ``s + i`` at the next ``reset()`` (worker k's
  first environment with ``s + k N/W``);
* the exploration counter zeta is one counter, in this process: at each step worker k counts on
  from ``zeta`` plus the moves of the workers before it, so zeta advances in environment order as
  it does in one batched env (exactly in training mode, where every action but CAPTURE moves; in
  evaluation mode a forced CAPTURE of an earlier worker can shift a later one's count by one
  for that step).

Scores, and so rewards, may differ in the last bits: each worker batches its own views through
the CNN and its view cache holds its own environments' views.

A worker that dies (killed, out of memory, its node lost) is replaced: a new process, or the actor
Ray restarts, builds its environments again and resets them with fresh seeds. The step that was
lost ends their episodes: ``done`` with ``TimeLimit.truncated``, reward 0, the last observation
as ``terminal_observation``, success judged on the last view as at a truncation, and
``worker_restarted`` in the info. Training goes on. A worker that raises an exception passes it
on and is not restarted (the same inputs would fail again). After ``max_restarts`` replacements
of one worker: :class:`~autophoto.errors.EnvWorkerError`.

Worker processes are started with ``spawn``, ignore Ctrl-C (the learner decides what an
interrupt does), and die with the process that started them.
"""

from __future__ import annotations

import os
import signal
import traceback
import warnings
import weakref
from dataclasses import dataclass

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from ..constants import CAPTURE_ACTION
from ..errors import EnvClosedError, EnvWorkerError, InputError
from .photo_env import Counter
from .ranges import check_workers  # noqa: F401 - re-exported
from .vector import check_actions, stack_views

RAY_EXTRA = "pip install 'autophoto[ray]'"


class WorkerDied(Exception):
    """A worker's process or actor is gone (raised to :class:`WorkerVecEnv`, which replaces it)."""


def machine_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


@dataclass(frozen=True)
class Placement:
    """Where the env workers of a run go.

    ``ray``: None for processes on this machine; ``"local"`` for a Ray instance started here (the
    machine's cores, every port on 127.0.0.1, stopped when the env closes); otherwise the address
    of a running Ray cluster (``"auto"``, ``"HOST:PORT"``, ``"ray://HOST:PORT"``), which is left
    running. ``cpus``: threads of each worker (for Ray, the CPUs each actor declares); None: this
    machine's cores divided among the workers (at least 1). ``gpus``: GPUs each Ray actor
    declares (its aesthetic model then runs on one). ``max_restarts``: replacements of one
    worker before the run gives up."""

    ray: str | None = None
    cpus: int | None = None
    gpus: float = 0.0
    max_restarts: int = 3

    def __post_init__(self):
        if self.ray is not None and (not isinstance(self.ray, str) or not self.ray.strip()):
            raise InputError(f"ray must be None, 'local' or a Ray address, got {self.ray!r}")
        if self.cpus is not None and (isinstance(self.cpus, bool) or not isinstance(self.cpus, int) or self.cpus < 1):
            raise InputError(f"worker cpus must be an integer >= 1 (or None: the cores / the workers), got {self.cpus!r}")
        if not isinstance(self.gpus, (int, float)) or not 0 <= self.gpus:
            raise InputError(f"worker gpus must be a number >= 0, got {self.gpus!r}")
        if self.gpus and self.ray is None:
            raise InputError("worker GPUs are declared to Ray: give --ray (worker processes use the GPU when the "
                             "machine has one)")
        if isinstance(self.max_restarts, bool) or not isinstance(self.max_restarts, int) or self.max_restarts < 0:
            raise InputError(f"max_restarts must be an integer >= 0, got {self.max_restarts!r}")

    def check(self) -> None:
        """Raise :class:`~autophoto.errors.EnvWorkerError` now when this placement cannot run
        here (Ray asked for but not installed); imports nothing."""
        if self.ray is not None:
            import importlib.util

            if importlib.util.find_spec("ray") is None:
                raise EnvWorkerError(f"--ray runs the env workers as Ray actors, but Ray is not installed: {RAY_EXTRA}")

    def cpus_for(self, workers: int) -> int:
        """The threads (Ray: declared CPUs) of each of ``workers`` workers."""
        return int(self.cpus) if self.cpus is not None else max(1, machine_cores() // int(workers))


# -- the worker side ---------------------------------------------------------------------------------
def scorer_payload(scorer) -> dict:
    """What a worker rebuilds ``scorer`` from: its preset, batch size and weights as numpy arrays
    (plain data: no module object crosses)."""
    m = scorer.model
    return {"width": int(m.width), "preset_name": m.preset_name, "preset": scorer.preset,
            "batch_size": int(scorer.batch_size),
            "state_dict": {k: v.detach().to("cpu").numpy().copy() for k, v in m.state_dict().items()}}


def scorer_from_payload(p: dict):
    """The :class:`~autophoto.aesthetics.model.Scorer` of a :func:`scorer_payload`, on this
    worker's device (a GPU where it has one)."""
    import torch

    from ..aesthetics.model import AestheticNet, Scorer

    model = AestheticNet(width=p["width"], preset_name=p["preset_name"])
    model.preset = p["preset"]
    model.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in p["state_dict"].items()}, strict=True)
    return Scorer(model, p["preset"], batch_size=p["batch_size"])


class EnvWorker:
    """One env worker: a :class:`~autophoto.env.vector.BatchedAutoPhotoVecEnv` of its share of
    the environments, driven by :class:`WorkerVecEnv` (in a process of its own, or as a Ray actor).

    ``scorer``: a :func:`scorer_payload` (None: the environments' default model); ``threads``:
    torch's and llvmpipe's threads here; ``env_kwargs``: the batched env's other arguments."""

    def __init__(self, n_envs: int, config=None, scorer: dict | None = None, threads: int = 1,
                 env_kwargs: dict | None = None):
        from .._proc import limit_threads

        limit_threads(int(threads))
        from .vector import BatchedAutoPhotoVecEnv

        sc = scorer_from_payload(scorer) if scorer is not None else None
        self.vec = BatchedAutoPhotoVecEnv(int(n_envs), scorer=sc, config=config, **dict(env_kwargs or {}))

    def describe(self) -> dict:
        import socket

        s = self.vec.scorer
        return {"pid": os.getpid(), "host": socket.gethostname(), "observation_space": self.vec.observation_space,
                "action_space": self.vec.action_space, "scorer_hash": str(s.hash), "device": str(s.device),
                "preset": s.preset.name}

    def reset(self, seed: int | None, options: list):
        if seed is not None:
            self.vec.seed(int(seed))
        self.vec.set_options([dict(o or {}) for o in options])
        obs = self.vec.reset()
        return obs, list(self.vec.reset_infos)

    def step(self, actions, zeta: int):
        """One step from exploration count ``zeta``: ``(obs, rewards, dones, infos, moves, reset
        infos of the environments that ended and restarted)``."""
        self.vec.zeta.value = int(zeta)
        obs, rews, dones, infos = self.vec.step(np.asarray(actions))
        resets = [self.vec.reset_infos[i] if d else None for i, d in enumerate(dones)]
        return obs, rews, dones, infos, self.vec.zeta.value - int(zeta), resets

    def get_attr(self, name: str, indices: list):
        return self.vec.get_attr(name, indices)

    def set_attr(self, name: str, value, indices: list) -> None:
        self.vec.set_attr(name, value, indices)

    def env_method(self, name: str, args, kwargs, indices: list):
        return self.vec.env_method(name, *args, indices=indices, **kwargs)

    def env_is_wrapped(self, wrapper_class, indices: list):
        return self.vec.env_is_wrapped(wrapper_class, indices)

    def get_images(self):
        return list(self.vec.get_images())

    def cache_info(self) -> dict:
        return self.vec.cache_info()

    def close(self) -> None:
        self.vec.close()


def _portable(e: BaseException) -> BaseException:
    """``e`` when it can be pickled (to reach the learner through the pipe), else a RuntimeError
    with its type and message."""
    import pickle

    try:
        pickle.dumps(e)
        return e
    except Exception:  # noqa: BLE001 - any exception that does not pickle is described instead
        return RuntimeError(f"{type(e).__name__}: {e}")


def _process_main(conn, spec: dict) -> None:
    """A worker process: build the :class:`EnvWorker`, then answer ``(method, args)`` requests
    with ``("ok", result, None)`` or ``("err", exception, traceback)`` until ``close`` or until
    the pipe closes (the learner is gone)."""
    from .._proc import set_death_signal

    set_death_signal()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        worker = EnvWorker(**spec)
        conn.send(("ok", worker.describe(), None))
    except Exception as e:  # noqa: BLE001 - passed on to the learner
        conn.send(("err", _portable(e), traceback.format_exc()))
        return
    while True:
        try:
            method, args = conn.recv()
        except (EOFError, OSError):
            break
        try:
            msg = ("ok", getattr(worker, method)(*args), None)
        except Exception as e:  # noqa: BLE001 - passed on to the learner
            msg = ("err", _portable(e), traceback.format_exc())
        try:
            conn.send(msg)
        except (OSError, EOFError):
            break
        if method == "close":
            break


# -- the learner side: transports --------------------------------------------------------------------
class ProcessWorker:
    """An :class:`EnvWorker` in a process of its own (spawned; daemonic; a pipe to it)."""

    def __init__(self, index: int, spec: dict):
        import multiprocessing as mp

        self.index, self.spec, self.ctx = int(index), spec, mp.get_context("spawn")
        self.proc = self.conn = None
        self.pid: int | None = None
        self._dead: str | None = None
        self._start()

    def _start(self) -> None:
        parent, child = self.ctx.Pipe(duplex=True)
        p = self.ctx.Process(target=_process_main, args=(child, self.spec), name=f"autophoto-env-worker-{self.index}",
                             daemon=True)
        p.start()
        child.close()  # only the worker holds its end: its death is an EOF here
        self.proc, self.conn, self.pid, self._dead = p, parent, p.pid, None

    @property
    def name(self) -> str:
        return f"env worker {self.index} (pid {self.pid})"

    def _death(self) -> str:
        self.proc.join(timeout=2)
        code = self.proc.exitcode
        if code is None:
            return f"{self.name} stopped answering ({self._dead})"
        if code < 0:
            try:
                how = f"killed by {signal.Signals(-code).name}"
            except ValueError:
                how = f"killed by signal {-code}"
        else:
            how = f"exited with code {code}"
        return f"{self.name} died: {how}"

    def submit(self, method: str, *args) -> None:
        if self._dead is not None:
            return
        try:
            self.conn.send((method, args))
        except (OSError, EOFError) as e:  # a broken pipe: the worker is gone
            self._dead = f"its pipe broke: {e}"

    def result(self):
        if self._dead is None:
            try:
                status, value, tb = self.conn.recv()
            except (OSError, EOFError) as e:
                self._dead = f"its pipe closed: {type(e).__name__}"
        if self._dead is not None:
            raise WorkerDied(self._death())
        if status == "err":
            value.add_note(f"raised in {self.name}:\n{tb}")
            raise value
        return value

    def restart(self) -> dict:
        """A new worker in place of this one (the old one ended first); its description."""
        self.kill()
        self._start()
        return self.result()

    def kill(self) -> None:
        if self.proc is not None and self.proc.is_alive():
            self.proc.kill()
        if self.proc is not None:
            self.proc.join(timeout=5)
        if self.conn is not None:
            self.conn.close()

    def close(self, timeout: float = 10.0) -> None:
        """Close the worker's environments and end it (killed when it does not end in ``timeout`` s)."""
        if self.proc is None:
            return
        if self._dead is None and self.proc.is_alive():
            try:
                self.conn.send(("close", ()))
                if self.conn.poll(timeout):
                    self.conn.recv()
            except (OSError, EOFError):
                pass
            self.proc.join(timeout=timeout)
        self.kill()
        self.proc = None


class ProcessPool:
    """Worker processes on this machine."""

    def worker(self, index: int, spec: dict) -> ProcessWorker:
        return ProcessWorker(index, spec)

    def close(self) -> None:
        return None


def make_pool(placement: Placement, workers: int):
    """The pool that starts ``placement``'s workers (Ray imported only for a Ray placement)."""
    if placement.ray is None:
        return ProcessPool()
    from .ray_workers import RayPool

    return RayPool(placement, workers)


def _close_all(workers: list, pool) -> None:
    for w in workers:
        try:
            w.close()
        except Exception:  # noqa: BLE001 - closing the others matters more
            pass
    pool.close()


@dataclass(frozen=True)
class WorkerScorer:
    """The aesthetic model of the env workers, as the learner knows it: its hash, preset and device
    (the model itself lives in the workers)."""

    hash: str
    preset: str
    device: str


def lost_episode(info: dict, obs: np.ndarray, why: str) -> dict:
    """The info of an episode a dead worker took with it: ended as at a truncation (judged on the
    last view known), ``TimeLimit.truncated``, its last observation as ``terminal_observation``."""
    out = {k: info[k] for k in ("scene", "start_pose", "start_score", "pose", "score", "tau", "steps", "collisions",
                                "trajectory") if k in info}
    score, tau, start = info.get("score"), info.get("tau"), info.get("start_score")
    out.update(final_pose=info.get("pose"), final_score=score, forced_capture=False,
               success=bool(score is not None and tau is not None and score > tau),
               better_than_init=bool(score is not None and start is not None and score > start))
    out.setdefault("steps", 0)
    out.setdefault("collisions", 0)
    out.update({"TimeLimit.truncated": True, "terminal_observation": np.array(obs, dtype=np.float32, copy=True),
                "worker_restarted": why})
    return out


class WorkerVecEnv(VecEnv):
    """``n_envs`` AutoPhoto environments in ``workers`` env workers (an SB3 ``VecEnv``).

    ``config``: the environments' :class:`~autophoto.env.config.EnvConfig`; ``scorer``: their
    aesthetic model (copied to every worker; None: each worker loads the environments' default);
    ``placement``: a :class:`Placement` (default: processes on this machine); every other
    keyword goes to each worker's :class:`~autophoto.env.vector.BatchedAutoPhotoVecEnv`.

    ``zeta`` is the run's exploration counter (set it to continue a run); ``scorer`` the model
    given, or a :class:`WorkerScorer` naming the workers' model; ``restarts`` counts each
    worker's replacements and ``pids`` their current process ids. Attributes set with
    ``set_attr`` are not carried over to a replacement.
    """

    def __init__(self, n_envs: int, workers: int, config=None, scorer=None, placement: Placement | None = None,
                 **env_kwargs):
        n_envs, workers = check_workers(n_envs, workers)
        placement = placement if placement is not None else Placement()
        placement.check()
        self.placement, self.n_workers, self.per = placement, workers, n_envs // workers
        self.zeta = Counter()
        self.restarts = [0] * workers
        self._seed_next: int | None = None  # the seed of the next reset (seed())
        self._seed_root = 0  # the last seed given: the replacements' seeds derive from it
        self._stale: set[int] = set()  # workers replaced outside a step: their episodes end at the next one
        self._closed = False
        spec = {"n_envs": self.per, "config": config,
                "scorer": scorer_payload(scorer) if scorer is not None else None,
                "threads": placement.cpus_for(workers), "env_kwargs": dict(env_kwargs)}
        self._pool = make_pool(placement, workers)
        self._workers: list = []
        try:
            for k in range(workers):
                self._workers.append(self._pool.worker(k, spec))
            descs = []
            for w in self._workers:
                try:
                    descs.append(w.result())
                except WorkerDied as e:
                    raise EnvWorkerError(f"an env worker could not be started: {e}") from None
        except BaseException:
            _close_all(self._workers, self._pool)
            raise
        self._finalizer = weakref.finalize(self, _close_all, list(self._workers), self._pool)
        hashes = {d["scorer_hash"] for d in descs}
        want = str(scorer.hash) if scorer is not None else None
        if len(hashes) != 1 or (want is not None and hashes != {want}):
            self.close()
            raise EnvWorkerError(f"the env workers loaded different aesthetic models ({sorted(hashes)}"
                                 f"{f', expected {want}' if want else ''}); check that every node has the same weights")
        d0 = descs[0]
        self.scorer = scorer if scorer is not None else WorkerScorer(d0["scorer_hash"], d0["preset"], d0["device"])
        self.descriptions = descs
        super().__init__(n_envs, d0["observation_space"], d0["action_space"])
        self._last_obs = np.zeros((n_envs,) + self.observation_space.shape, dtype=np.float32)
        self._last_info: list[dict] = [{} for _ in range(n_envs)]
        self._actions = None

    # -- helpers -------------------------------------------------------------------------------
    @property
    def pids(self) -> list[int | None]:
        """The process id of each worker now."""
        return [w.pid for w in self._workers]

    def _span(self, k: int) -> range:
        return range(k * self.per, (k + 1) * self.per)

    def _replace(self, k: int, err: Exception) -> None:
        """Replace worker ``k`` after ``err`` (its death), counting the replacements."""
        while True:
            self.restarts[k] += 1
            if self.restarts[k] > self.placement.max_restarts:
                raise EnvWorkerError(f"{err}; env worker {k} was replaced {self.placement.max_restarts} time(s) "
                                     "already (max_restarts), so the run stops here: resume it with --resume") from None
            warnings.warn(f"{err}: replacing it, its {self.per} environment(s) restart their episodes",
                          RuntimeWarning, stacklevel=3)
            try:
                self.descriptions[k] = self._workers[k].restart()
                return
            except WorkerDied as e:
                err = e

    def _fresh_seed(self, k: int) -> int:
        ss = np.random.SeedSequence([int(self._seed_root) & 0xFFFFFFFF, k, self.restarts[k]])
        return int(ss.generate_state(1)[0] & 0x7FFFFFFF)

    def _reset_replacement(self, k: int):
        """Reset a replaced worker's environments with fresh seeds: ``(obs, reset infos)``."""
        while True:
            w = self._workers[k]
            w.submit("reset", self._fresh_seed(k), [{}] * self.per)
            try:
                return w.result()
            except WorkerDied as e:
                self._replace(k, e)

    def _call(self, method: str, per_worker: dict) -> dict:
        """``{k: result}`` of ``method`` on the workers ``per_worker`` names (``{k: args}``), in
        parallel; a worker that dies is replaced and asked again (its episodes end at the next step)."""
        self._check_open()
        for k, args in per_worker.items():
            self._workers[k].submit(method, *args)
        out = {}
        for k, args in per_worker.items():
            while True:
                try:
                    out[k] = self._workers[k].result()
                    break
                except WorkerDied as e:
                    self._replace(k, e)
                    self._stale.add(k)
                    self._workers[k].submit(method, *args)
        return out

    def _groups(self, indices) -> dict:
        """``{k: [(position, local index)]}`` of global environment ``indices``."""
        groups: dict = {}
        for pos, i in enumerate(self._get_indices(indices)):
            groups.setdefault(int(i) // self.per, []).append((pos, int(i) % self.per))
        return groups

    def _by_env(self, method: str, indices, *args) -> list:
        groups = self._groups(indices)
        res = self._call(method, {k: (*args, [j for _, j in items]) for k, items in groups.items()})
        out: list = [None] * sum(len(v) for v in groups.values())
        for k, items in groups.items():
            for (pos, _), v in zip(items, res[k]):
                out[pos] = v
        return out

    def _check_open(self) -> None:
        if self._closed:
            raise EnvClosedError("this WorkerVecEnv was closed (its workers ended); make a new one to go on")

    # -- VecEnv API ----------------------------------------------------------------------------
    def seed(self, seed: int | None = None):
        self._seed_next = None if seed is None else int(seed)
        if seed is not None:
            self._seed_root = int(seed)
        return super().seed(seed)

    def reset(self):
        self._check_open()
        base, self._seed_next = self._seed_next, None
        opts = [dict(o or {}) for o in self._options]
        res = self._call("reset", {k: (None if base is None else base + k * self.per, opts[k * self.per:(k + 1) * self.per])
                                   for k in range(self.n_workers)})
        self._stale.clear()  # every environment starts afresh, and the learner sees it
        if base is not None:
            self.zeta.value = 0  # a seeded reset starts a new run, as in one batched env
        obs = np.zeros((self.num_envs,) + self.observation_space.shape, dtype=np.float32)
        for k in range(self.n_workers):
            o, infos = res[k]
            for j, i in enumerate(self._span(k)):
                obs[i], self.reset_infos[i], self._last_info[i] = o[j], infos[j], infos[j]
        self._last_obs = obs.copy()
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions) -> None:
        self._check_open()
        # checked here, so that no worker steps when one action is bad
        checked = check_actions(actions, [self.action_space] * self.num_envs)
        checked = np.asarray(checked, dtype=np.int64)
        base = int(self.zeta.value)
        for k, w in enumerate(self._workers):
            mine = checked[k * self.per:(k + 1) * self.per]
            w.submit("step", mine, base)
            base += int(np.count_nonzero(mine != CAPTURE_ACTION))  # the moves of this step (training mode)
        self._actions = checked

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        self._actions = None
        n = self.num_envs
        obs = np.zeros((n,) + self.observation_space.shape, dtype=np.float32)
        rews = np.zeros(n, dtype=np.float32)
        dones = np.zeros(n, dtype=bool)
        infos: list = [None] * n
        moves = 0
        for k, w in enumerate(self._workers):
            span = self._span(k)
            try:
                o, r, d, inf, m, resets = w.result()
                lost = k in self._stale
            except WorkerDied as e:
                self._replace(k, e)
                o, resets = self._reset_replacement(k)
                r, d, inf, m, lost = np.zeros(self.per), np.ones(self.per, bool), [{}] * self.per, 0, True
                why = str(e)
            else:
                why = "the worker was replaced before this step"
            self._stale.discard(k)
            moves += int(m)
            for j, i in enumerate(span):
                if lost:  # the episode the dead worker had is over; a new one starts at o[j]
                    infos[i], rews[i], dones[i] = lost_episode(self._last_info[i], self._last_obs[i], why), 0.0, True
                    self.reset_infos[i] = self._last_info[i] = (resets[j] if resets[j] is not None else
                                                                inf[j] if not d[j] else {})
                else:
                    infos[i], rews[i], dones[i] = inf[j], r[j], bool(d[j])
                    if d[j]:
                        self.reset_infos[i] = resets[j]
                    self._last_info[i] = resets[j] if d[j] else inf[j]
                obs[i] = o[j]
        self.zeta.value += moves
        self._last_obs = obs.copy()
        return obs, rews, dones, infos

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._finalizer.detach()
        _close_all(self._workers, self._pool)

    def get_images(self):
        res = self._call("get_images", {k: () for k in range(self.n_workers)})
        return [img for k in range(self.n_workers) for img in res[k]]

    def render(self, mode: str | None = None):
        """The N current RGB views, (N, H, W, 3) uint8 (``mode='tiled'``: one tiled image)."""
        return stack_views(self.get_images(), mode)

    def get_attr(self, attr_name: str, indices=None) -> list:
        return self._by_env("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        self._by_env_none("set_attr", indices, attr_name, value)

    def _by_env_none(self, method: str, indices, *args) -> None:
        groups = self._groups(indices)
        self._call(method, {k: (*args, [j for _, j in items]) for k, items in groups.items()})

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return self._by_env("env_method", indices, method_name, method_args, method_kwargs)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return self._by_env("env_is_wrapped", indices, wrapper_class)

    def cache_info(self) -> list[dict]:
        """Each worker's view-cache statistics (see ``BatchedAutoPhotoVecEnv.cache_info``)."""
        res = self._call("cache_info", {k: () for k in range(self.n_workers)})
        return [res[k] for k in range(self.n_workers)]


__all__ = ["WorkerVecEnv", "Placement", "EnvWorker", "WorkerScorer", "check_workers", "machine_cores",
           "scorer_payload", "scorer_from_payload", "lost_episode", "RAY_EXTRA"]
