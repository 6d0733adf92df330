"""Env workers as Ray actors (``--ray``): the transport of :class:`~autophoto.env.workers.WorkerVecEnv`
whose workers are :class:`~autophoto.env.workers.EnvWorker` actors, placed by Ray anywhere in the
cluster with the CPUs (and GPUs) they declare, and restarted by Ray when they die
(``max_restarts``). Ray is imported here only, when such a pool is made (``pip install
'autophoto[ray]'``).

A pool without an address starts a Ray instance on this machine with its cores (or the CPUs the
workers declare, when more), no dashboard and every port on 127.0.0.1 (unless
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER`` says otherwise), usage statistics off (unless
``RAY_USAGE_STATS_ENABLED`` says otherwise), and stops it, its processes included, when it closes. A pool given an address connects to that running cluster and only
disconnects at the end. Where Ray is already initialised in this process, the pool uses that
instance and leaves it as it found it.
"""

from __future__ import annotations

import os
import time

from ..errors import EnvWorkerError
from .workers import EnvWorker, Placement, WorkerDied, machine_cores

#: how long a restarting actor may take to answer again (seconds)
RESTART_WAIT_S = 300.0


def _children() -> set[int]:
    import psutil

    return {p.pid for p in psutil.Process().children(recursive=True)}


def _end_new_ray_processes(before: set[int]) -> None:
    """Kill the Ray processes this process started since ``before`` (its children then)."""
    import psutil

    procs = []
    for p in psutil.Process().children(recursive=True):
        try:
            if p.pid not in before and "ray" in " ".join(p.cmdline()):
                procs.append(p)
        except psutil.Error:
            continue
    for p in procs:
        try:
            p.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(procs, timeout=10)


class RayPool:
    """The Ray session and actor class of one :class:`~autophoto.env.workers.WorkerVecEnv`."""

    def __init__(self, placement: Placement, workers: int):
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        local = placement.ray == "local"
        if local:  # read when ray is imported: every port of the instance started here on the loopback
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        try:
            import ray
        except ImportError as e:
            raise EnvWorkerError(f"--ray needs Ray ({e}): pip install 'autophoto[ray]'") from None
        self.ray, self.placement = ray, placement
        self.started = False
        self._refs: dict = {}  # the large constructor arguments, held so that a restarted actor finds them
        if not ray.is_initialized():
            kw = dict(include_dashboard=False, dashboard_host="127.0.0.1", logging_level="WARNING",
                      log_to_driver=True)
            if local:
                # the machine's cores, or as many CPUs as the workers declare (processes would share the cores too)
                cpus = max(machine_cores(), placement.cpus_for(workers) * int(workers))
                kw.update(address="local", num_cpus=cpus, object_store_memory=512 * 2**20)
            else:
                kw.update(address=placement.ray)
            for attempt in (1, 2):  # a loaded machine can miss Ray's start-up deadline once
                before = _children()
                try:
                    ray.init(**kw)
                    break
                except Exception as e:  # noqa: BLE001 - Ray raises plain exceptions here
                    ray.shutdown()
                    _end_new_ray_processes(before)  # a start that failed leaves its processes running
                    if attempt == 2 or not local:
                        where = "start here" if local else f"connect to {placement.ray!r}"
                        raise EnvWorkerError(f"Ray could not {where}: {type(e).__name__}: {e}") from None
            self.started = True
        try:
            self._check_resources(workers)
        except BaseException:
            self.close()
            raise
        self.actor_class = ray.remote(EnvWorker)

    def put(self, value):
        """``value`` in Ray's object store, held as long as this pool (an actor that Ray restarts is
        built again from its constructor's arguments, which must outlive the first build)."""
        if id(value) not in self._refs:
            self._refs[id(value)] = (value, self.ray.put(value))
        return self._refs[id(value)][1]

    def _check_resources(self, workers: int) -> None:
        have = self.ray.cluster_resources()
        cpus, gpus = self.placement.cpus_for(workers), float(self.placement.gpus)
        need = {"CPU": cpus * workers, "GPU": gpus * workers}
        short = {k: (v, have.get(k, 0.0)) for k, v in need.items() if v and v > have.get(k, 0.0) + 1e-9}
        if short:
            what = "; ".join(f"{v:g} {k} ({workers} workers x {v / workers:g}), the cluster has {h:g}"
                             for k, (v, h) in short.items())
            raise EnvWorkerError(f"the env workers need {what}: use fewer --env-workers, a smaller --worker-cpus / "
                                 "--worker-gpus, or a larger cluster")

    def worker(self, index: int, spec: dict) -> RayWorker:
        return RayWorker(self, index, spec)

    def close(self) -> None:
        self._refs = {}
        if self.started and self.ray.is_initialized():
            self.ray.shutdown(wait_for_processes=True)
        self.started = False


class RayWorker:
    """An :class:`~autophoto.env.workers.EnvWorker` actor (restarted by Ray when it dies)."""

    def __init__(self, pool: RayPool, index: int, spec: dict):
        self.ray, self.index = pool.ray, int(index)
        p = pool.placement
        self.actor = pool.actor_class.options(num_cpus=int(spec["threads"]), num_gpus=float(p.gpus),
                                              max_restarts=int(p.max_restarts), max_task_retries=0).remote(
            **{**spec, "scorer": pool.put(spec["scorer"]) if spec.get("scorer") is not None else None})
        self.pid: int | None = None
        self._ref = self.actor.describe.remote()

    @property
    def name(self) -> str:
        return f"env worker {self.index} (Ray actor, pid {self.pid})"

    def submit(self, method: str, *args) -> None:
        self._ref = getattr(self.actor, method).remote(*args)

    def result(self):
        ref, self._ref = self._ref, None
        try:
            out = self.ray.get(ref)
        except self.ray.exceptions.RayActorError as e:
            err = WorkerDied(f"{self.name} died: {type(e).__name__}: {(str(e).splitlines() or [''])[0][:300]}")
            err.temporary = isinstance(e, self.ray.exceptions.ActorUnavailableError)
            raise err from None
        if isinstance(out, dict) and "pid" in out and "scorer_hash" in out:
            self.pid = out["pid"]  # a description: the actor's process now
        return out

    def restart(self) -> dict:
        """Wait until Ray has restarted the actor; its description."""
        t0 = time.monotonic()
        while True:
            self.submit("describe")
            try:
                return self.result()
            except WorkerDied as e:
                if not getattr(e, "temporary", False) or time.monotonic() - t0 > RESTART_WAIT_S:
                    raise
                time.sleep(0.5)

    def close(self, timeout: float = 10.0) -> None:
        try:
            self.ray.get(self.actor.close.remote(), timeout=timeout)
        except Exception:  # noqa: BLE001 - a dead or hung actor is killed below all the same
            pass
        try:
            self.ray.kill(self.actor, no_restart=True)
        except Exception:  # noqa: BLE001 - already gone
            pass


__all__ = ["RayPool", "RayWorker", "RESTART_WAIT_S"]
