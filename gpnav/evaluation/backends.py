"""Where trials run: this process, a pool of local processes, or Ray actors (local or a cluster).

A backend takes jobs (what a run shares, a trial number, a seed) and hands each finished trial's
``TrialOutput`` to a callback in the calling process, which writes it; workers write nothing, so
a Ray cluster needs no shared file system. Each worker process keeps its terrain and its PyBullet
world (``shared_world``) for all of its trials. A worker that dies loses only the trial it ran,
which is run again (at most ``MAX_ATTEMPTS`` times).

Backends live across ``run_trials`` calls (``gpnav sweep`` runs many combinations on one pool);
use them as context managers.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import multiprocessing as mp
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.errors import ConfigError, GpnavError
from gpnav.ingest.scan import Scan
from gpnav.simulation.terrain import Terrain

BACKENDS = ("local", "ray")
MAX_ATTEMPTS = 3  # runs of one trial whose worker died before it gives up
RAY_INSTALL = "the ray backend needs Ray: pip install 'gpnav[ray]' (or pip install 'ray==2.58.*')"


@dataclass
class TrialSpec:
    """What every trial of a run shares (picklable, sent to the workers)."""

    terrain: Terrain | None  # None: the named environment, rebuilt in each worker
    env: str | None
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]
    cfg: GpnavConfig
    method: str
    record: bool
    terrain_key: str = ""  # digest of a loaded terrain: workers keep one copy of each

    def __post_init__(self) -> None:
        if self.terrain is not None and not self.terrain_key:
            t = self.terrain
            digest = hashlib.blake2b(np.ascontiguousarray(t.heights).tobytes(), digest_size=16)
            digest.update(repr((t.geometry, t.name)).encode())
            self.terrain_key = digest.hexdigest()


@dataclass
class Job:
    spec: TrialSpec
    trial: int
    seed: int


@dataclass
class TrialOutput:
    """A finished trial as a worker returns it: its CSV row, arrays and (recording) scans."""

    trial: int
    row: dict[str, Any]
    arrays: dict[str, np.ndarray]
    scans: list[Scan] = field(default_factory=list)


_TERRAINS: dict[str, Terrain] = {}


def _terrain(spec: TrialSpec) -> Terrain:
    """The spec's terrain, the same object for every trial this process runs on it (so its
    PyBullet heightfield is built once)."""
    if spec.terrain is None:
        from gpnav.simulation.environments import environment

        return environment(spec.env or "")  # cached per process
    kept = _TERRAINS.get(spec.terrain_key)
    if kept is None:
        _TERRAINS.clear()  # one loaded terrain at a time
        kept = _TERRAINS[spec.terrain_key] = spec.terrain
    return kept


def run_job(job: Job) -> TrialOutput:
    """One trial, in whatever process runs it."""
    import torch

    from gpnav.evaluation.trial import run_trial

    torch.set_num_threads(1)
    spec = job.spec
    result = run_trial(
        _terrain(spec),
        spec.start_xy,
        spec.goal_xy,
        spec.cfg,
        job.seed,
        method=spec.method,
        keep_scans=spec.record,
    )
    row = {"trial": job.trial, "seed": job.seed, **result.row}
    return TrialOutput(job.trial, row, {**result.trajectory, **result.plans}, result.scans)


class Backend:
    """Runs jobs and calls ``finish`` with each output as it arrives (in the caller)."""

    name = "serial"
    workers = 1

    def run(self, jobs: list[Job], finish: Callable[[TrialOutput], None]) -> None:
        for job in jobs:
            finish(run_job(job))

    def close(self) -> None:
        """Stop the workers (idempotent)."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


class LocalBackend(Backend):
    """``workers`` spawned processes (this process alone for one worker or one job). The pool
    is started on first use and kept; a pool whose process died is replaced and the trials it
    had not finished are submitted again."""

    name = "local"

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ConfigError(f"workers must be at least 1, got {workers}")
        self.workers = workers
        self._pool: cf.ProcessPoolExecutor | None = None

    def _executor(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=mp.get_context("spawn"),
                initializer=_worker_init,
            )
        return self._pool

    def run(self, jobs: list[Job], finish: Callable[[TrialOutput], None]) -> None:
        if self.workers == 1 or len(jobs) <= 1:
            super().run(jobs, finish)
            return
        attempts = dict.fromkeys((j.trial for j in jobs), 0)
        pending = list(jobs)
        while pending:
            pool = self._executor()
            futures: dict[cf.Future, Job] = {}
            unsent: list[Job] = []
            for j in pending:
                try:
                    futures[pool.submit(run_job, j)] = j
                except cf.process.BrokenProcessPool:  # a worker died while these were sent
                    unsent.append(j)
            pending = unsent
            try:
                for fut in cf.as_completed(futures):
                    try:
                        out = fut.result()
                    except cf.process.BrokenProcessPool:
                        job = futures[fut]
                        attempts[job.trial] += 1
                        if attempts[job.trial] >= MAX_ATTEMPTS:
                            raise GpnavError(
                                f"trial {job.trial}: its worker died {MAX_ATTEMPTS} times"
                            ) from None
                        pending.append(job)
                        continue
                    finish(out)
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise
            if pending:  # the pool broke: a fresh one for what it lost or never took
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class TrialWorker:
    """A Ray actor: one process that runs trials and keeps its terrain and PyBullet world."""

    def __init__(self) -> None:
        _worker_init()

    def run(self, job: Job) -> TrialOutput:
        return run_job(job)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError(RAY_INSTALL) from None
    return ray


class RayBackend(Backend):
    """``workers`` Ray actors on the cluster at ``address`` (None: a local Ray started for the
    run, with ``workers`` CPUs). Actors are created on first use and kept; an actor that dies is
    replaced and its trial runs again."""

    name = "ray"

    def __init__(self, workers: int, address: str | None = None) -> None:
        if workers < 1:
            raise ConfigError(f"workers must be at least 1, got {workers}")
        self.ray = _import_ray()
        self.workers = workers
        self.address = address
        self._started = False
        self._actors: list[Any] = []

    def _start(self) -> None:
        ray = self.ray
        if not ray.is_initialized():
            options = ray_init_options(self.workers if self.address is None else None)
            try:
                ray.init(address=self.address, **options)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                where = self.address or "a local Ray"
                raise ConfigError(f"cannot start or reach {where}: {exc}") from None
            self._started = True
        self._remote = ray.remote(num_cpus=1)(TrialWorker)

    def _actor(self) -> Any:
        return self._remote.remote()

    def run(self, jobs: list[Job], finish: Callable[[TrialOutput], None]) -> None:
        if not jobs:
            return
        ray = self.ray
        if not self._actors:
            self._start()
            self._actors = [self._actor() for _ in range(min(self.workers, len(jobs)))]
        queue = list(jobs)
        attempts = dict.fromkeys((j.trial for j in jobs), 0)
        running: dict[Any, tuple[int, Job]] = {}  # object ref -> (actor slot, job)

        def submit(slot: int) -> None:
            if queue:
                job = queue.pop(0)
                running[self._actors[slot].run.remote(job)] = (slot, job)

        for slot in range(len(self._actors)):
            submit(slot)
        try:
            while running:
                ready, _ = ray.wait(list(running), num_returns=1)
                ref = ready[0]
                slot, job = running.pop(ref)
                try:
                    out = ray.get(ref)
                except ray.exceptions.RayActorError:
                    attempts[job.trial] += 1
                    if attempts[job.trial] >= MAX_ATTEMPTS:
                        raise GpnavError(
                            f"trial {job.trial}: its Ray worker died {MAX_ATTEMPTS} times"
                        ) from None
                    self._actors[slot] = self._actor()  # a fresh worker; the trial runs again
                    queue.insert(0, job)
                    submit(slot)
                    continue
                except ray.exceptions.RayTaskError as exc:
                    cause = getattr(exc, "cause", None)
                    if isinstance(cause, GpnavError):  # bad input: one line, as locally
                        raise cause from None
                    raise
                finish(out)
                submit(slot)
        except BaseException:
            self.close()  # the actors stop with what they ran; finished trials are written
            raise

    def close(self) -> None:
        for actor in self._actors:
            self.ray.kill(actor)
        self._actors = []
        if self._started:
            self.ray.shutdown()
            self._started = False


def ray_init_options(num_cpus: int | None) -> dict[str, Any]:
    """``ray.init`` options: no dashboard, worker logs kept out of the terminal, one thread a
    worker; for a local Ray (``num_cpus``), workers import gpnav from where this process did."""
    env_vars = {"OMP_NUM_THREADS": "1"}
    options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
    if num_cpus is not None:
        options["num_cpus"] = num_cpus
        root = str(Path(__file__).resolve().parents[2])
        env_vars["PYTHONPATH"] = os.pathsep.join(
            p for p in (root, os.environ.get("PYTHONPATH", "")) if p
        )
    options["runtime_env"] = {"env_vars": env_vars}
    return options


def make_backend(
    name: str = "local", workers: int | None = None, address: str | None = None
) -> Backend:
    """The named backend with ``workers`` workers (default: this machine's CPU count)."""
    workers = default_workers() if workers is None else workers
    if name == "local":
        if address is not None:
            raise ConfigError("--address goes with --backend ray")
        return LocalBackend(workers)
    if name == "ray":
        return RayBackend(workers, address)
    raise ConfigError(f"unknown backend {name!r} (known: {', '.join(BACKENDS)})")


def default_workers() -> int:
    """The CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def jobs_for(spec: TrialSpec, trials: Iterable[int], seed: int) -> list[Job]:
    """Trial i of a run with base seed ``seed`` uses seed + i."""
    return [Job(spec, i, seed + i) for i in trials]
