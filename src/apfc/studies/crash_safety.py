"""Crash safety of `apfc sweep` and the memory of repeated runs (issue 18, "what holds"):

- client kills: a sweep of RUNS runs on a scheduler and two workers (separate processes,
  loopback), its client (`apfc sweep --scheduler ... --out DIR`, a process) killed with
  SIGKILL `--client-kills` times, the k-th once (k + 1) / (kills + 2) of the rows are on
  disk, each time restarted with `--resume`, then completed with `--resume`;
- worker kills: the same sweep from scratch, one worker killed with SIGKILL
  `--worker-kills` times while it runs (a fresh worker started after each kill);
- each: the rows in results.parquet (all RUNS, each run_id once), and every part file
  readable (no corrupt part);
- memory: `--rss-runs` runs of `apfc.simulate` in one process, its resident set size after
  each (psutil).

    python -m apfc.studies.crash_safety [--runs 2000] [--client-kills 6] [--worker-kills 5]
                                        [--rss-runs 300] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from apfc.controllers import registry
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate

DASK = Path(sys.executable).with_name("dask")
BATCH = 4  # runs per task in spec_text: one part file each


SWEEP_RUN = 0.05  # s, a crash-safety sweep's run


def shortened_amplitudes(duration: float) -> list[float]:
    """The paper's motion shortened to `duration`: its amplitudes scaled by (duration /
    2.2 s)^2, so that its accelerations stay the paper's (unscaled, a 0.05 s run asks 1936
    times them, and every run ends tracking_lost)."""
    scenario = Scenario.from_toml(PAPER_SCARA)
    scale = (duration / scenario.timing.duration) ** 2
    return [a * scale for a in scenario.reference.amplitude]


def spec_text(runs: int) -> str:
    """A spec of `runs` short runs (SWEEP_RUN of the SCARA, pid and model_based)."""
    points = max(1, runs // 2)
    amplitudes = ", ".join(repr(a) for a in shortened_amplitudes(SWEEP_RUN))
    return ('name = "crash"\nscenario = "scara"\ncontrollers = ["pid", "model_based"]\n'
            f'batch_size = {BATCH}\n[set]\n"timing.duration" = {SWEEP_RUN}\n'
            f'"reference.amplitude" = [{amplitudes}]\n'
            '[[axes]]\nname = "m"\npath = "payload.mass"\n'
            f"grid = {{start = 0.5, stop = 3.0, num = {points}}}\n")


class Cluster:
    """`dask scheduler` and `dask worker`s as processes on 127.0.0.1, no dashboards."""

    def __init__(self, directory: Path, workers: int = 2):
        self.directory = directory
        scheduler_file = directory / "scheduler.json"
        self.processes = [self._start([str(DASK), "scheduler", "--host", "127.0.0.1",
                                       "--port", "0", "--no-dashboard",
                                       "--scheduler-file", str(scheduler_file)])]
        deadline = time.monotonic() + 120
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.5)
        self.address = json.loads(scheduler_file.read_text())["address"]
        self.workers = [self.add_worker() for _ in range(workers)]

    def _start(self, command):
        return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                cwd=self.directory)

    def add_worker(self):
        worker = self._start([str(DASK), "worker", self.address, "--nthreads", "1",
                              "--no-nanny", "--host", "127.0.0.1", "--no-dashboard"])
        self.processes.append(worker)
        return worker

    def close(self):
        """The workers first, then the scheduler. All at once, one close in 9 waited out
        the 20 s below for a process that had not left (a worker, it seems, still saying
        goodbye to its leaving scheduler; the client-kill test then took 56 s, not 12); in
        this order 8 closes of 8 took 0.9-1.5 s."""
        workers, scheduler = self.processes[1:], self.processes[:1]
        for group in (workers, scheduler):
            for process in group:
                if process.poll() is None:
                    process.terminate()
            for process in group:
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()


def part_rows(out: Path) -> int:
    """Rows in the part files written so far, counted as BATCH per file (reading hundreds
    of parts at every poll was slow enough to let a client finish before its kill); the
    parts are read, and checked, at the end."""
    parts = out / "parts"
    return BATCH * sum(1 for _ in parts.glob("*.parquet")) if parts.is_dir() else 0


def check(out: Path, runs: int) -> dict:
    import pandas as pd

    frame = pd.read_parquet(out / "results.parquet")
    parts = sorted((out / "parts").glob("*.parquet"))
    readable = 0
    for part in parts:
        pd.read_parquet(part)
        readable += 1
    return {"rows": int(len(frame)), "unique_run_ids": int(frame["run_id"].nunique()),
            "ok": int((frame["status"] == "ok").sum()), "expected": runs,
            "parts": len(parts), "parts_readable": readable}


def _sweep_on_a_cluster(directory: Path, runs: int, name: str):
    """The spec of `runs` runs, its results directory, a cluster of worker processes, and
    the `apfc sweep` command line that sends the spec to it."""
    spec = directory / "spec.toml"
    spec.write_text(spec_text(runs))
    out = directory / name
    cluster = Cluster(directory)
    command = [sys.executable, "-m", "apfc.cli", "sweep", str(spec), "--scheduler",
               cluster.address, "--out", str(out)]
    return out, cluster, command


def client_kills(directory: Path, runs: int, kills: int) -> dict:
    out, cluster, command = _sweep_on_a_cluster(directory, runs, "out-client")
    killed_at = []
    try:
        env = {**os.environ, "CI": "true"}
        for k in range(kills):
            # The k-th kill once (k + 1) / (kills + 2) of the rows are on disk: spread over
            # the sweep, each mid-way through a client's run.
            target = (k + 1) * runs // (kills + 2)
            client = subprocess.Popen(command + (["--resume"] if k else []),
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      env=env)
            deadline = time.monotonic() + 600
            while time.monotonic() < deadline and client.poll() is None:
                if (out / "parts").is_dir() and part_rows(out) >= target:
                    break
                time.sleep(0.05)
            if client.poll() is not None:
                killed_at.append(None)  # it finished before the kill
                continue
            client.send_signal(signal.SIGKILL)
            client.wait(timeout=30)
            killed_at.append(part_rows(out))
        done = subprocess.run(command + ["--resume"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, env=env, text=True, timeout=1800)
        if done.returncode != 0:
            raise RuntimeError(f"the final --resume failed: {done.stderr.strip()}")
    finally:
        cluster.close()
    return {"kills": kills, "rows_on_disk_after_each_kill": killed_at, **check(out, runs)}


def worker_kills(directory: Path, runs: int, kills: int) -> dict:
    out, cluster, command = _sweep_on_a_cluster(directory, runs, "out-worker")
    killed = []
    try:
        client = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  env={**os.environ, "CI": "true"}, text=True)
        step = max(8, runs // (kills + 2))
        for k in range(kills):
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline and client.poll() is None:
                if (out / "parts").is_dir() and part_rows(out) >= (k + 1) * step:
                    break
                time.sleep(0.05)
            if client.poll() is not None:
                break
            victim = next(w for w in cluster.workers if w.poll() is None)
            victim.send_signal(signal.SIGKILL)
            victim.wait(timeout=30)
            cluster.workers.remove(victim)
            cluster.workers.append(cluster.add_worker())
            killed.append(part_rows(out))
        _, err = client.communicate(timeout=1800)
        if client.returncode != 0:
            raise RuntimeError(f"the sweep failed: {err.strip()}")
    finally:
        cluster.close()
    return {"kills": len(killed), "rows_on_disk_at_each_kill": killed, **check(out, runs)}


def rss(runs: int) -> dict:
    import psutil

    # The paper's motion shortened to 0.5 s, its accelerations kept.
    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source"})
    document["timing"]["duration"] = 0.5
    document["reference"]["amplitude"] = shortened_amplitudes(0.5)
    scenario = Scenario.from_dict(document, source=PAPER_SCARA)
    process = psutil.Process()
    samples = []
    for k in range(runs):
        names = registry.names()
        simulate(scenario, names[k % len(names)])
        samples.append(process.memory_info().rss / 2**20)
    samples = np.asarray(samples)
    tail = samples[len(samples) // 3:]
    slope = np.polyfit(np.arange(len(tail)), tail, 1)[0] * 100 if len(tail) > 1 else 0.0
    return {"runs": runs, "rss_mib_after_run": {str(k): float(samples[k - 1])
                                                 for k in (1, 10, 100, runs) if k <= runs},
            "rss_mib_max": float(samples.max()),
            "slope_mib_per_100_runs_last_two_thirds": float(slope)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000, help="runs in the killed sweeps")
    parser.add_argument("--client-kills", type=int, default=6, help="SIGKILLs of the client")
    parser.add_argument("--worker-kills", type=int, default=5, help="SIGKILLs of a worker")
    parser.add_argument("--rss-runs", type=int, default=300, help="runs for the RSS record")
    parser.add_argument("--json", default=None, help="write the report as JSON here")
    args = parser.parse_args(argv)
    report = {}
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as name:
        directory = Path(name)
        if args.client_kills:
            (directory / "c").mkdir()
            report["client_kills"] = client_kills(directory / "c", args.runs, args.client_kills)
            print("client kills:", report["client_kills"], flush=True)
        if args.worker_kills:
            (directory / "w").mkdir()
            report["worker_kills"] = worker_kills(directory / "w", args.runs, args.worker_kills)
            print("worker kills:", report["worker_kills"], flush=True)
    if args.rss_runs:
        report["rss"] = rss(args.rss_runs)
        print("rss:", report["rss"], flush=True)
    report["wall_s"] = time.perf_counter() - start
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
