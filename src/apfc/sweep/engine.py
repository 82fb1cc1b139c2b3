"""The sweep engine on Dask distributed.

`sweep(spec, client=None)` runs every run of a spec in batches (one Dask task per batch,
so that the per-task overhead stays small next to the runs) and returns one row per run
(apfc.sweep.results). Without a client it starts a LocalCluster: processes, one thread
each, as many workers as cores. With `out`, each finished batch is written at once as its
own Parquet part file (atomically: written aside, then renamed), so a sweep that is killed
loses only the batches in flight, and `resume=True` runs only what is missing.

A run that diverges, or that the scenario or the core rejects, is a row (status
"diverged" or "error", with the message), never a crash; so is a batch whose worker died
more often than the scheduler allows (distributed's KilledWorker).
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import time
from contextlib import ExitStack
from pathlib import Path

import pandas as pd

from apfc.sweep import results
from apfc.sweep.spec import Run, SweepSpec

# Default batching: about this many tasks per worker, at most MAX_BATCH runs each. Many
# short tasks keep the idle tail small (the last worker to finish runs alone for about
# half a batch); a task costs the scheduler a few ms, small next to ~8 runs of ~40 ms.
TASKS_PER_WORKER = 50
MAX_BATCH = 8
# How long connecting to a given scheduler (--scheduler) may take before the one-line
# "cannot reach" error; Dask retries a refused connection until then.
CONNECT_TIMEOUT = "10s"


def run_batch(spec: SweepSpec, runs: list[Run]) -> list[dict]:
    """Run a batch (on a worker, or here): one row per run, in order. Runs that share a
    point share its scenario, which is built once."""
    import socket

    from apfc.simulation import SimulationDiverged, simulate

    worker = f"{socket.gethostname()}:{os.getpid()}"
    rows = []
    scenarios: dict = {}
    for run in runs:
        start, start_cpu = time.perf_counter(), time.thread_time()
        key = json.dumps(run.point, default=str)
        try:
            if key not in scenarios:
                try:
                    scenarios = {key: spec.scenario(run.values)}  # one point at a time
                except ValueError as error:
                    scenarios = {key: error}
            scenario = scenarios[key]
            if isinstance(scenario, Exception):
                raise scenario
            result = simulate(scenario, run.controller, run.plant)
            row = results.ok_row(run, result)
        except SimulationDiverged as error:
            row = results.failed_row(run, "diverged", error)
        except Exception as error:  # noqa: BLE001 - a failed run is a row, never a crash
            row = results.failed_row(run, "error", error)
        # The CPU interval inside the wall one (read in the opposite order).
        row["cpu_time_s"] = time.thread_time() - start_cpu
        row["wall_time_s"] = time.perf_counter() - start
        row["worker"] = worker
        rows.append(row)
    return rows


def warm_worker() -> str:
    """Import what a run needs, so that a worker's first batch does not pay for it (run on
    every worker as part of the cluster's start)."""
    import apfc.simulation  # noqa: F401 - numpy, pinocchio, pydantic, the C++ core
    import apfc.sweep.results  # noqa: F401

    return f"{os.getpid()}"


def batches(runs: list[Run], size: int) -> list[list[Run]]:
    """Consecutive runs (a point's controllers and plants are neighbours) in batches."""
    return [runs[i:i + size] for i in range(0, len(runs), size)]


def default_batch_size(total: int, workers: int) -> int:
    return max(1, min(MAX_BATCH, math.ceil(total / max(1, workers * TASKS_PER_WORKER))))


# What the fork server imports before it forks any worker (Dask's own list first).
FORK_SERVER_PRELOAD = ("apfc.simulation", "apfc.sweep.results")


def _preload_fork_server() -> None:
    """Dask's forkserver context, with apfc's modules added to the server's preload (it
    takes effect when the server starts, at the first worker of this process)."""
    import dask
    from distributed.utils import get_mp_context

    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        context = get_mp_context()  # sets Dask's preload list once per process
    from multiprocessing import forkserver

    preload = list(getattr(forkserver._forkserver, "_preload_modules", None) or [])
    context.set_forkserver_preload(preload + [m for m in FORK_SERVER_PRELOAD
                                              if m not in preload])


def local_cluster(workers: int | None = None, start_method: str | None = None,
                  dashboard: bool = False):
    """A LocalCluster on loopback: processes, one thread each, `workers` (default: cores).
    Every socket it opens listens on 127.0.0.1: the scheduler, the workers, the nannies and
    their HTTP servers, which serve nothing (not even /health) unless `dashboard=True`
    (then Dask's dashboard and its /info and /json pages; they have no authentication).

    start_method: how the worker processes start (multiprocessing's "fork", "spawn" or
    "forkserver"); None is "forkserver" on Linux, Dask's configured method elsewhere. A
    fork server is started once per process, single-threaded, with apfc's simulation
    imported, and forks every worker from itself: the workers inherit the imports as
    forked ones do, without forking this process while its other threads (Dask's event
    loop, which writes warnings to stderr) may hold a lock. "fork" did: a worker forked
    while a thread held stderr's lock blocked on its first write, and the sweep hung (seen
    twice in the test suite under pytest-xdist)."""
    import dask
    from distributed import LocalCluster

    # imported before a "fork", so that its workers inherit them (the fork server imports
    # them itself: FORK_SERVER_PRELOAD)
    import apfc.simulation  # noqa: F401
    import apfc.sweep.results  # noqa: F401

    if start_method is None:
        start_method = "forkserver" if sys.platform.startswith("linux") else dask.config.get(
            "distributed.worker.multiprocessing-method")
    if start_method not in ("fork", "spawn", "forkserver"):
        raise ValueError(f"start_method must be fork, spawn or forkserver, not {start_method!r}")
    if start_method == "forkserver":
        _preload_fork_server()
    # Dask reads the method when it starts each worker process (within this call). The
    # scheduler and the workers always open an HTTP server (on this loopback host); without
    # the dashboard it serves no route at all (Dask's default serves /info, /json, ...).
    settings = {"distributed.worker.multiprocessing-method": start_method}
    if not dashboard:
        settings.update({"distributed.scheduler.http.routes": [],
                         "distributed.worker.http.routes": []})
    with dask.config.set(settings):
        return LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                            processes=True, host="127.0.0.1",
                            # a free loopback port: ":0" alone would bind every interface
                            dashboard_address="127.0.0.1:0" if dashboard else None,
                            worker_dashboard_address=None,
                            silence_logs=logging.ERROR)


def is_loopback_address(address: str) -> bool:
    """Whether a scheduler address (tcp://HOST:PORT, tls://..., HOST:PORT) is on this machine's
    loopback interface."""
    import ipaddress
    from urllib.parse import urlsplit

    host = urlsplit(address if "://" in address else f"tcp://{address}").hostname or ""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def security(tls_ca: str | None = None, tls_cert: str | None = None,
             tls_key: str | None = None, dask_config: str | None = None):
    """Dask's TLS security for a remote scheduler (docs/sweeps.md): the CA that signed the
    scheduler's certificate and this client's certificate and key, or a Dask
    configuration file that gives them (distributed.comm.tls.*). None when nothing is
    given and the Dask configuration asks for no TLS."""
    import dask
    import yaml
    from distributed.security import Security

    from apfc.scenario import file_problem

    given = {"--tls-ca": tls_ca, "--tls-cert": tls_cert, "--tls-key": tls_key}
    for option, path in [*given.items(), ("--dask-config", dask_config)]:
        if path is not None:
            problem = file_problem(Path(path), 1 << 20)
            if problem:
                raise ValueError(f"{option} '{path}' {problem}")
    if dask_config is not None:
        try:
            config = yaml.safe_load(Path(dask_config).read_text()) or {}
        except (yaml.YAMLError, UnicodeDecodeError) as error:
            raise ValueError(f"--dask-config '{dask_config}' is not valid YAML: "
                             f"{' '.join(str(error).split())}") from None
        if not isinstance(config, dict):
            raise ValueError(f"--dask-config '{dask_config}' must be a mapping of Dask settings")
        # Read within the file's settings only (the process's configuration stays as it was).
        with dask.config.set(dask.config.merge(dask.config.config, config)):
            return security(tls_ca, tls_cert, tls_key)
    if any(given.values()):
        if not (tls_ca and tls_cert and tls_key):
            missing = ", ".join(option for option, path in given.items() if not path)
            raise ValueError(f"TLS needs --tls-ca, --tls-cert and --tls-key together; "
                             f"missing {missing}")
        return Security(tls_ca_file=tls_ca, tls_client_cert=tls_cert, tls_client_key=tls_key,
                        require_encryption=True)
    configured = Security()  # from the Dask configuration (distributed.comm.tls.*)
    return configured if configured.require_encryption or configured.tls_ca_file else None


def quiet_by_default() -> bool:
    """No progress bar in CI, or when stderr is not a terminal."""
    return os.environ.get("CI", "").lower() == "true" or not sys.stderr.isatty()


def sweep(spec, client=None, *, workers: int | None = None, out=None, resume: bool = False,
          batch_size: int | None = None, progress: bool | None = None,
          report: dict | None = None, dashboard: bool = False,
          security=None) -> pd.DataFrame:
    """Run a sweep; one row per run of `spec` (a SweepSpec, a spec TOML path or a dict).

    client: a distributed.Client, or a scheduler address; None starts a LocalCluster of
    `workers` processes. out: the results directory (Parquet part files in out/parts,
    all rows in out/results.parquet at the end). resume: skip the runs already in out.
    progress: a progress bar (None: on, unless in CI or stderr is not a terminal).
    report: if given, filled with counts and timings (JSON-ready). dashboard: the
    LocalCluster's dashboard, on 127.0.0.1 (its address goes into `report`). security: a
    distributed.security.Security for a scheduler address (see `security()`); a
    scheduler off this machine is reached only with TLS."""
    if not isinstance(spec, SweepSpec):
        spec = SweepSpec.from_dict(spec) if isinstance(spec, dict) else SweepSpec.from_toml(spec)
    runs = spec.runs()
    store = results.Store(out, spec) if out is not None else None
    done_rows = []
    if store is not None:
        done_rows = store.open(resume)
    done_ids = {row["run_id"] for row in done_rows}
    todo = [run for run in runs if run.run_id not in done_ids and not run.same_as]
    copies = [run for run in runs if run.run_id not in done_ids and run.same_as]

    started = time.perf_counter()
    new_rows: list[dict] = []
    with ExitStack() as stack:
        if todo:
            client = _connect(client, stack, workers, dashboard, security, report)
            n_workers = max(1, len(client.scheduler_info().get("workers", {})))
            client.run(warm_worker)
            size = batch_size or spec.batch_size or default_batch_size(len(todo), n_workers)
            cluster_ready = time.perf_counter()
            bar = _progress_bar(len(runs) - len(copies), len(done_ids), done_rows, progress)
            try:
                new_rows = _run_batches(client, spec, batches(todo, size), store, bar, done_rows)
            finally:
                bar.close()
        else:
            n_workers, size, cluster_ready = 0, 0, started
    finished = time.perf_counter()

    copied = _copies(copies, done_rows + new_rows, store)
    frame = results.frame(spec, done_rows + new_rows + copied)
    if store is not None:
        store.write_all(frame)
    if report is not None:
        report.update({
            "spec": spec.name, "runs": len(runs), "ran": len(new_rows), "copied": len(copied),
            "skipped_done": len(done_ids & {r.run_id for r in runs}),
            "workers": n_workers, "batch_size": size,
            "wall_s": finished - started, "cluster_start_s": cluster_ready - started,
            "compute_wall_s": finished - cluster_ready,
            "status": frame["status"].value_counts().to_dict(),
            "out": str(store.directory) if store is not None else None,
        })
    return frame


def _connect(client, stack: ExitStack, workers, dashboard: bool, security, report):
    """A distributed.Client: `client` itself, one of a scheduler address (reached on this
    machine, or with TLS only), or of a LocalCluster started here (None); those made here
    close with `stack`."""
    from distributed import Client

    if client is None:
        cluster = stack.enter_context(local_cluster(workers, dashboard=dashboard))
        client = stack.enter_context(Client(cluster))
        if dashboard:  # said now: it is of use while the sweep runs
            print(f"sweep: the Dask dashboard is at {cluster.dashboard_link}", file=sys.stderr)
            if report is not None:
                report["dashboard"] = cluster.dashboard_link
        return client
    if not isinstance(client, str):
        return client
    address = client
    tls = security is not None and security.require_encryption
    if not is_loopback_address(address) and not tls:
        raise ValueError(
            f"the Dask scheduler {address!r} is not on this machine: reach it with "
            "TLS (tls://..., --tls-ca, --tls-cert, --tls-key or a Dask config "
            "file; docs/sweeps.md)")
    if address.startswith("tls://") and not tls:
        raise ValueError(f"the scheduler {address!r} speaks TLS: give --tls-ca, "
                         "--tls-cert and --tls-key, or a Dask config file")
    if tls and not address.startswith("tls://"):
        raise ValueError(f"with TLS the scheduler address must be tls://..., got "
                         f"{address!r}")
    try:
        return stack.enter_context(Client(address, timeout=CONNECT_TIMEOUT, security=security))
    except (OSError, TimeoutError) as error:
        raise ValueError(f"cannot reach the Dask scheduler at {address!r}: "
                         f"{' '.join(str(error).split())}") from None


def _run_batches(client, spec: SweepSpec, todo: list[list[Run]], store, bar,
                 done_rows: list[dict]) -> list[dict]:
    """Submit every batch, and take the rows as they finish: each batch written to the
    store at once, the bar advanced; a batch whose task failed (e.g. KilledWorker) is a
    row of status "error" per run."""
    from distributed import as_completed

    futures = [client.submit(run_batch, spec, batch, pure=False, retries=0) for batch in todo]
    batch_of = dict(zip(futures, todo))
    new_rows: list[dict] = []
    for future in as_completed(futures):
        batch = batch_of.pop(future)
        try:
            rows = future.result()
        except Exception as error:  # noqa: BLE001 - e.g. KilledWorker
            rows = [results.failed_row(run, "error", error) for run in batch]
        future.release()
        if store is not None:
            store.write_part(rows)
        new_rows += rows
        bar.update(len(rows))
        failures = sum(r["status"] != "ok" for r in done_rows + new_rows)
        bar.set_postfix(failures=failures, refresh=False)
    return new_rows


def _copies(copies: list[Run], rows: list[dict], store) -> list[dict]:
    """The rows of the runs that an axis cannot change (Run.same_as): the identical run's
    row under their id, written as a part of their own (so that --resume finds them)."""
    by_id = {row["run_id"]: row for row in rows}
    copied = [results.copied_row(run, by_id[run.same_as]) for run in copies
              if run.same_as in by_id]
    if store is not None and copied:
        store.write_part(copied)
    return copied


def _progress_bar(total: int, initial: int, done_rows: list[dict], progress: bool | None):
    from tqdm.auto import tqdm

    disable = quiet_by_default() if progress is None else not progress
    bar = tqdm(total=total, initial=initial, unit="run", disable=disable, dynamic_ncols=True,
               desc="sweep", smoothing=0.1)
    bar.set_postfix(failures=sum(r["status"] != "ok" for r in done_rows))
    return bar
