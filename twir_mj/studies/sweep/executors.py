"""Where a sweep's runs execute: in this process, in a local process pool, or on a Ray cluster.

Every executor takes the same tasks (scenario data, source, plant, run id) and calls
`record(row)` once per finished run, in the order runs finish, from the calling thread; the
caller appends and flushes each row (`twir_mj.studies.sweep.run.run_sweep`), so results.jsonl means the same
whatever ran the runs. A run that raises is a `failed` row (`execute`); so is a run whose worker
died on Ray (after Ray's retries).

- `run_local(tasks, record, workers)`: one worker runs in this process; more run in a pool
  started once, forked from this process after it has imported the simulation stack (so a worker
  starts in milliseconds instead of importing MuJoCo again), or from a forkserver that preloads it
  where fork is unsafe (other threads alive) or unavailable. Workers ignore Ctrl-C (the parent
  cancels the queued runs and waits for those in flight) and, on Linux, die with the parent.
- `run_local_batch(tasks, record, workers, threads=1)`: the same on the batched engine (`twir sweep
  --engine batch`, the local default): the tasks in lockstep chunks (`chunks`), each chunk one
  `execute_batch` (`twir_mj.batch.simulate_batch`), its lines those `execute` gives one at a time
  (apart from wall_time_s), recorded as the chunk finishes.
- `RayExecutor(address).run(tasks, record, max_in_flight)`: the runs as Ray tasks (one CPU
  each) on the cluster at `address`, or on a local Ray started for the sweep; the package is
  shipped by Ray's runtime environment (`runtime_env()`: py_modules), so a cluster's nodes need
  only the dependencies installed. Ray is imported here only, when the executor opens (the
  optional extra `twir_mj[cluster]`).

Tasks are submitted longest first (by simulated duration, then in sweep order), and a worker
compiles each MuJoCo model once per parameter set (a small cache of compiled models, copied per
run), so a pool's tail and a run's fixed cost stay short.
"""

from __future__ import annotations

import copy
import math
import os
import signal
import sys
import threading
from collections import OrderedDict
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from twir_mj.errors import ScenarioError, UsageError

__all__ = ["ENGINES", "EXECUTORS", "STATUSES", "RayExecutor", "Task", "chunks", "execute", "execute_batch", "longest_first",
           "run_local", "run_local_batch", "runtime_env", "task_duration", "usable_cpus"]

Task = tuple[dict[str, Any], str, str, str]
"""(scenario data, source named in errors, plant, run id)."""
Record = Callable[[dict[str, Any]], None]

EXECUTORS = ("local", "ray")
STATUSES = ("completed", "fell", "diverged", "failed")
"""The status of a result line: a run's (sim.Status) or failed (invalid, raised, its worker died)."""
MAX_REASON_CHARS = 400
"""A failed run's reason is cut to this (an error names the base's path, which may be long)."""
SUMMARY_KEYS = ("status", "reason", "t_end", "rms_error", "final_error", "max_abs_error", "max_abs_torque",
                "settling_time_5pct", "d_hat_rms_error_after_2s", "wall_time_s")
"""The summary figures a result line keeps."""
MODEL_CACHE_SIZE = 8
"""Compiled MuJoCo models a worker keeps (one per parameter set and friction)."""
MAX_CHUNK = 32
"""Most runs of a sweep stepped in lockstep by one worker at a time (the batched engine gains
little past ~32 robots; a killed sweep loses at most the chunks in flight)."""
MIN_ROUNDS = 4
"""Chunks per pool worker at least (so the pool's tail is short, and a kill loses a small share)."""
ENGINES = ("batch", "single")
"""How a local sweep steps its runs: in lockstep chunks (`run_local_batch`) or one at a time (`run_local`)."""
RAY_OBJECT_STORE_BYTES = 100 * 1024**2
"""Object store of a local Ray started for a sweep (results are a few hundred bytes each)."""

_models: OrderedDict[Any, Any] = OrderedDict()


def _plant(scenario: Any, plant: str) -> Any:
    """The plant of one run: a name, or for MuJoCo a plant on a copy of a cached compiled model."""
    if plant != "mujoco":
        return plant
    from twir_mj.sim.robot import model_key, scenario_model, scenario_plant

    key = model_key(scenario)
    model = _models.get(key)
    if model is None:
        model = _models[key] = scenario_model(scenario)
        while len(_models) > MODEL_CACHE_SIZE:
            _models.popitem(last=False)
    _models.move_to_end(key)
    return scenario_plant(scenario, "mujoco", copy.deepcopy(model))


def execute(task: Task) -> dict[str, Any]:
    """Run one sweep task: (scenario data, source, plant, run id) → its result line (without the
    values, controller and plant, which the caller adds)."""
    data, source, plant, run_id = task
    from twir_mj.output.metrics import summarize
    from twir_mj.scenario.schema import parse_scenario
    from twir_mj.sim.loop import simulate

    try:
        scenario = parse_scenario(data, source, default_name=str(data.get("name", "run")))
        s = summarize(simulate(scenario, _plant(scenario, plant)))
    except Exception as exc:  # noqa: BLE001 - a run that raises (or is invalid) is a result of the sweep
        return _failed(run_id, exc)
    return {"id": run_id} | {k: s[k] for k in SUMMARY_KEYS if k in s}


def _failed(run_id: str, exc: BaseException) -> dict[str, Any]:
    """A failed run's row, as `execute` writes it."""
    if isinstance(exc, ScenarioError):
        return {"id": run_id, "status": "failed", "reason": f"invalid: {exc}"[:MAX_REASON_CHARS]}
    return {"id": run_id, "status": "failed", "reason": f"{type(exc).__name__}: {exc}"[:MAX_REASON_CHARS]}


def execute_batch(tasks: Sequence[Task], threads: int = 1) -> list[dict[str, Any]]:
    """Run a chunk of sweep tasks of one plant in lockstep (`twir_mj.batch.simulate_batch` on
    `threads` threads); their result lines in order, each `execute(task)`'s (apart from
    wall_time_s, the batch's wall time per run). A task whose scenario is invalid is its failed
    line, as `execute` writes it; when the batch raises (a run that raises), every run of the
    chunk is run again alone by `execute`, so the lines are still the single runs'."""
    from twir_mj.batch.engine import simulate_batch
    from twir_mj.output.metrics import summarize
    from twir_mj.scenario.schema import parse_scenario

    rows: list[dict[str, Any] | None] = [None] * len(tasks)
    valid: list[tuple[int, Any]] = []
    for i, (data, source, _plant_name, run_id) in enumerate(tasks):
        try:
            valid.append((i, parse_scenario(data, source, default_name=str(data.get("name", "run")))))
        except Exception as exc:  # noqa: BLE001 - an invalid run is a result of the sweep
            rows[i] = _failed(run_id, exc)
    if valid:
        plant = tasks[valid[0][0]][2]
        try:
            results = simulate_batch([sc for _, sc in valid], plant, threads=threads)
        except Exception:  # noqa: BLE001 - some run raises: each one alone, as the single path
            return [execute(task) for task in tasks]
        for (i, _), result in zip(valid, results):
            try:
                s = summarize(result)
            except Exception as exc:  # noqa: BLE001
                rows[i] = _failed(tasks[i][3], exc)
            else:
                rows[i] = {"id": tasks[i][3]} | {k: s[k] for k in SUMMARY_KEYS if k in s}
    return [row for row in rows if row is not None]


def task_duration(data: dict[str, Any]) -> float:
    """The simulated duration [s] a run's scenario data asks for (0 when it names none usable)."""
    d = data.get("duration")
    return float(d) if isinstance(d, (int, float)) and not isinstance(d, bool) and math.isfinite(d) else 0.0


def longest_first(tasks: Sequence[Task]) -> list[Task]:
    """The tasks by simulated duration, longest first (a stable sort: ties keep sweep order)."""
    return sorted(tasks, key=lambda task: task_duration(task[0]), reverse=True)


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity where the OS has one, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _preload(plants: set[str]) -> None:
    """Import what a run needs, so that a forked worker starts with it loaded."""
    import twir_mj.output.metrics
    import twir_mj.scenario.schema
    import twir_mj.sim.loop

    if "mujoco" in plants:
        import twir_mj.plants.mujoco_plant  # noqa: F401 - loaded for the forked workers, not used here
    if "batch" in plants:
        import twir_mj.batch.engine  # noqa: F401 - likewise


def _init_worker() -> None:
    """A pool worker: Ctrl-C is the parent's to handle, SIGTERM ends it, and it dies with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def _context(plants: set[str]) -> Any:
    """fork (after preloading the stack here) where no other thread runs; else a preloading forkserver."""
    import multiprocessing as mp

    methods = mp.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        _preload(plants)
        return mp.get_context("fork")
    if "forkserver" in methods:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["twir_mj.studies.sweep.executors", "twir_mj.sim.loop", "twir_mj.output.metrics", "twir_mj.scenario.schema"]
                                   + (["twir_mj.plants.mujoco_plant"] if "mujoco" in plants else [])
                                   + (["twir_mj.batch.engine"] if "batch" in plants else []))
        return ctx
    return mp.get_context("spawn")


def run_local(tasks: Sequence[Task], record: Record, workers: int = 1, *, ordered: bool = False) -> None:
    """Run `tasks` here (workers ≤ 1) or in a pool of `workers` processes, at most `usable_cpus()`
    (more only share the same cores, each with its own memory); `record` each result. `ordered`:
    the tasks are already longest first (they may be built one at a time as they are taken)."""
    order = tasks if ordered else longest_first(tasks)
    workers = min(workers, usable_cpus(), len(order))
    if workers <= 1:
        for task in order:
            record(execute(task))
        return
    plants = {order[0][2]} if ordered else {t[2] for t in order}  # one sweep, one plant: its first task's
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context(plants),
                               initializer=_init_worker)
    queue: Iterator[Task] = iter(order)
    try:
        pending: set[Future[dict[str, Any]]] = set()
        window = 2 * workers  # a few queued beyond those running: the pool never waits, memory stays small
        for task in queue:
            pending.add(pool.submit(execute, task))
            if len(pending) >= window:
                break
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                record(fut.result())
                nxt = next(queue, None)
                if nxt is not None:
                    pending.add(pool.submit(execute, nxt))
    except BaseException:  # Ctrl-C, SIGTERM: drop the queued runs (those in flight end by
        pool.shutdown(wait=False, cancel_futures=True)  # themselves, unrecorded), re-raise
        raise
    pool.shutdown(wait=True)


def _period(task: Task) -> Any:
    """A task's control period as its scenario data gives it (None: the default)."""
    period = task[0].get("control_period")
    return period if isinstance(period, (int, float)) and not isinstance(period, bool) else repr(period)


def chunks(tasks: Sequence[Task], workers: int, most: int = MAX_CHUNK) -> Iterator[list[Task]]:
    """The tasks (already longest first) in lockstep chunks, in order: consecutive tasks of one
    control period, at most `most` each, sized so that the chunks come in whole rounds of `workers`,
    with a pool at least MIN_ROUNDS of them (162 tasks on 2 workers: 7 of 21 and one of 15; on 1:
    6 of 27; progress and a resume are per chunk). A chunk spans a narrow range of durations (longest first), so its robots end
    about together."""
    n = len(tasks)
    rounds = max(MIN_ROUNDS if workers > 1 else 1, math.ceil(n / (max(1, workers) * most)))
    size = max(1, math.ceil(n / (max(1, workers) * rounds)))
    chunk: list[Task] = []
    for task in tasks:
        if chunk and (len(chunk) >= size or _period(task) != _period(chunk[0])):
            yield chunk
            chunk = []
        chunk.append(task)
    if chunk:
        yield chunk


def run_local_batch(tasks: Sequence[Task], record: Record, workers: int = 1, *, threads: int = 1,
                    ordered: bool = False) -> None:
    """`run_local` on the batched engine: the tasks in lockstep chunks (`chunks`), each run by
    `execute_batch` on `threads` threads, here (workers ≤ 1) or in a pool of `workers` processes
    (at most `usable_cpus()`); `record` each result line as its chunk finishes, in task order."""
    order = tasks if ordered else longest_first(tasks)
    workers = max(1, min(workers, usable_cpus(), len(order)))
    if not order:
        return
    queue: Iterator[list[Task]] = chunks(order, workers)
    if workers <= 1:
        for chunk in queue:
            for row in execute_batch(chunk, threads):
                record(row)
        return
    plants = {order[0][2]}  # one sweep, one plant
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context(plants | {"batch"}),
                               initializer=_init_worker)
    try:
        pending: set[Future[list[dict[str, Any]]]] = set()
        for chunk in queue:  # one chunk queued beyond each running: a kill loses those in flight
            pending.add(pool.submit(execute_batch, chunk, threads))
            if len(pending) >= workers + 1:
                break
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                for row in fut.result():
                    record(row)
                nxt = next(queue, None)
                if nxt is not None:
                    pending.add(pool.submit(execute_batch, nxt, threads))
    except BaseException:  # Ctrl-C, SIGTERM: as run_local
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _ray_error(exc: BaseException) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return f"{type(exc).__name__}: {lines[0] if lines else ''}"[:200]


def _probe(address: str, timeout: float = 5.0) -> None:
    """A cluster address host:port (or ray://host:port) that accepts no connection: UsageError now,
    instead of ray.init retrying for minutes."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        if address in ("auto", "local"):
            return
        raise UsageError(f"--address: expected host:port, ray://host:port, auto or local (got {address!r})")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise UsageError(f"--address: cannot reach a Ray cluster at {address} ({exc.strerror or exc})") from None


def runtime_env() -> dict[str, Any]:
    """Ray's runtime environment that ships this package (py_modules) to the cluster's workers."""
    package = Path(__file__).resolve().parents[2]  # twir_mj/ (this module is twir_mj/studies/sweep/executors.py)
    return {"py_modules": [str(package)], "excludes": ["__pycache__", "*.pyc"], "env_vars": {"OPENBLAS_NUM_THREADS": "1"}}


class RayExecutor:
    """A connection to a Ray cluster for one sweep: `with RayExecutor(address) as ex: ex.run(...)`.

    address None: this process's Ray if the caller has already connected one (used as it is: pass
    `runtime_env()` to that ray.init), else a local Ray started here and stopped on exit. Opening
    raises UsageError when Ray is not installed or the cluster cannot be reached, before any run.
    """

    def __init__(self, address: str | None = None) -> None:
        self.address = address
        self._started = False
        self._ray: Any = None

    def __enter__(self) -> RayExecutor:
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no usage report sent anywhere
        try:
            import ray
        except ImportError:
            raise UsageError("--executor ray: Ray is not installed (pip install 'twir_mj[cluster]')") from None
        import logging

        self._ray = ray
        if self.address is None and ray.is_initialized():
            return self
        if self.address is not None:
            _probe(self.address)
        local = {"include_dashboard": False, "object_store_memory": RAY_OBJECT_STORE_BYTES} if self.address is None else {}
        try:
            ray.init(address=self.address, runtime_env=runtime_env(), log_to_driver=False,
                     logging_level=logging.WARNING, **local)
        except Exception as exc:  # noqa: BLE001 - ConnectionError, RuntimeError, ValueError, timeouts
            where = f"at {self.address}" if self.address else "(a local one)"
            raise UsageError(f"--address: cannot start or reach a Ray cluster {where} ({_ray_error(exc)})") from None
        self._started = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False

    def run(self, tasks: Sequence[Task], record: Record, max_in_flight: int | None = None, *,
            ordered: bool = False) -> None:
        """Run `tasks` as Ray tasks (one CPU each), longest first (`ordered`: they already are), at
        most `max_in_flight` at a time (None: two per CPU of the cluster); `record` each result."""
        ray = self._ray
        remote = ray.remote(num_cpus=1)(execute)
        if max_in_flight is None:
            max_in_flight = 2 * max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue: Iterator[Task] = iter(tasks if ordered else longest_first(tasks))
        pending: dict[Any, str] = {}  # object ref → run id
        try:
            for task in queue:
                pending[remote.remote(task)] = task[3]
                if len(pending) >= max_in_flight:
                    break
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    run_id = pending.pop(ref)
                    try:
                        row = ray.get(ref)
                    except ray.exceptions.RayError as exc:  # the worker died (after Ray's retries)
                        row = {"id": run_id, "status": "failed", "reason": _ray_error(exc)}
                    record(row)
                    nxt = next(queue, None)
                    if nxt is not None:
                        pending[remote.remote(nxt)] = nxt[3]
        except BaseException:
            for ref in pending:  # Ctrl-C, SIGTERM: the runs in flight are dropped, unrecorded
                try:
                    ray.cancel(ref, force=True)
                except Exception:  # noqa: BLE001 - best effort on the way out
                    pass
            raise
