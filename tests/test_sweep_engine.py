"""The sweep engine on a real Dask cluster: a scheduler and two workers as separate
processes (`dask scheduler`, `dask worker`, loopback only), a LocalCluster, a dead worker,
a dead client and --resume, divergences as rows, and the Parquet store."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("distributed")
from distributed import Client  # noqa: E402

import apfc  # noqa: E402
from apfc.cli import main  # noqa: E402
from apfc.scenario import Scenario  # noqa: E402
from apfc.scenario.shipped import PAPER_SCARA  # noqa: E402
from apfc.simulation import simulate  # noqa: E402
from apfc.sweep import SweepSpec, results  # noqa: E402
from apfc.sweep import engine  # noqa: E402

DASK = Path(sys.executable).with_name("dask")
SHORT = 0.2  # s: a shortened experiment for the quick sweeps: the paper's motion with
# its amplitudes scaled by (0.2 / 2.2)^2, which keeps its accelerations
SHORT_AMPLITUDE = [a * (SHORT / 2.2) ** 2 for a in (1.0, -1.2, 0.1, 2.0)]
SMALL = {"name": "small", "scenario": "scara", "controllers": ["pid", "model_based", "adaptive_paper"],
         "set": {"timing.duration": SHORT, "reference.amplitude": SHORT_AMPLITUDE},
         "axes": [{"name": "payload", "path": ["payload.mass", "payload.inertia"],
                   "scale": True, "values": [0.5, 1.0, 1.5]},
                  {"name": "friction", "path": ["friction.Fc", "friction.Fs", "friction.Fv"],
                   "scale": True, "values": [0.5, 2.0]}]}
# Longer runs for the kill tests: full 2.2 s experiments, two per task.
LONG = {"name": "long", "scenario": "scara", "controllers": ["adaptive_paper"], "batch_size": 2,
        "axes": [{"name": "gamma_m", "path": "controllers.adaptive.gamma_m",
                  "grid": {"start": 50.0, "stop": 150.0, "num": 24}}]}


def serial_row(point: dict, controller: str) -> dict:
    """The same run without the sweep machinery: the TOML, the overrides by hand."""
    document = tomllib.loads(PAPER_SCARA.read_text())
    document["timing"]["duration"] = SHORT
    document["reference"]["amplitude"] = SHORT_AMPLITUDE
    document["payload"]["mass"] *= point["payload"]
    document["payload"]["inertia"] *= point["payload"]
    for joint in document["friction"]:
        for key in ("Fc", "Fs", "Fv"):
            joint[key] = [point["friction"] * v for v in joint[key]]
    result = simulate(Scenario.from_dict(document, source=PAPER_SCARA), controller)
    return result.metrics


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two single-threaded workers, each its own process, on 127.0.0.1."""
    scheduler_file = tmp_path / "scheduler.json"
    common = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": tmp_path}
    processes = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                  **common)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [subprocess.Popen([str(DASK), "worker", address, "--nthreads", "1",
                                     "--no-nanny", "--host", "127.0.0.1", "--no-dashboard"],
                                    **common) for _ in range(2)]
        processes += workers
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            pids = set(client.run(os.getpid).values())
        assert pids == {w.pid for w in workers}
        yield {"address": address, "workers": workers}
    finally:
        # Killed at once: nothing here checks their shutdown, and on SIGTERM a worker whose
        # scheduler was leaving too often spent the whole 5 s the teardown waited for it
        # (the killed client's and the killed worker's tests: 5.5-5.9 s of teardown each).
        for process in reversed(processes):
            if process.poll() is None:
                process.kill()
        for process in processes:
            process.wait()


def _part_rows(directory: Path) -> pd.DataFrame:
    parts = sorted((directory / "parts").glob("*.parquet"))
    if not parts:
        return pd.DataFrame(columns=["run_id", "worker"])
    return pd.concat([pd.read_parquet(p).assign(part=p.name) for p in parts], ignore_index=True)


@pytest.mark.slow
def test_a_sweep_on_separate_scheduler_and_workers_gives_the_serial_rows(cluster, tmp_path):
    spec = SweepSpec.from_dict(SMALL)
    with Client(cluster["address"]) as client:
        frame = apfc.sweep(spec, client, out=tmp_path / "out", batch_size=4)
    assert len(frame) == 18 and list(frame["run_id"]) == [r.run_id for r in spec.runs()]
    assert (frame["status"] == "ok").all()
    # Both worker processes ran batches.
    assert {int(w.split(":")[1]) for w in frame["worker"]} == {w.pid for w in cluster["workers"]}
    for row in frame.itertuples():
        expected = serial_row({"payload": row.payload, "friction": row.friction}, row.controller)
        assert row.E_A == pytest.approx(expected["E_A"], rel=1e-12)
        assert list(row.E_A_per_joint) == pytest.approx(expected["per_joint"]["E_A"], rel=1e-12)
        assert row.friction_share == pytest.approx(expected["friction_share"], rel=1e-12)
        if row.controller == "adaptive_paper":
            assert row.m_hat == pytest.approx(expected["final_estimates"]["m"], rel=1e-12)
            assert len(row.theta_FS_hat) == 4 * 8
        else:
            assert np.isnan(row.m_hat)
    # The store holds the same rows: parts (each run once) and results.parquet.
    stored = results.read(tmp_path / "out")
    pd.testing.assert_frame_equal(stored, frame)
    parts = _part_rows(tmp_path / "out")
    assert sorted(parts["run_id"]) == sorted(frame["run_id"])
    assert parts["part"].nunique() == 5  # ceil(18 / 4) batches, one file each


def test_a_diverged_run_is_a_row_and_the_local_cluster_command_writes_json(tmp_path, capsys):
    spec = dict(SMALL, axes=[{"name": "K_S", "path": "controllers.K_S", "scale": True,
                              "values": [1.0, 300.0]}], controllers=["pid", "adaptive_paper"])
    spec.pop("name")
    path = tmp_path / "unstable.toml"
    path.write_text(_toml(spec))
    out, summary = tmp_path / "out", tmp_path / "summary.json"
    assert main(["sweep", str(path), "--workers", "2", "--out", str(out),
                 "--json", str(summary)]) == 0
    frame = pd.read_parquet(out / "results.parquet")
    by_gain = frame.set_index(["K_S", "controller"])["status"]
    # 300 x K_S: the 1 kHz sampled sliding-mode loop is far beyond its stability bound.
    assert by_gain[(300.0, "adaptive_paper")] == "diverged"
    assert by_gain[(1.0, "adaptive_paper")] == "ok" and by_gain[(1.0, "pid")] == "ok"
    diverged = frame[frame["status"] == "diverged"]
    assert diverged["message"].str.contains("SimulationDiverged").all()
    assert diverged["E_A"].isna().all()
    document = json.loads(summary.read_text())
    assert document["runs"] == 4 and document["workers"] == 2
    assert document["summary"]["adaptive_paper/pinocchio"]["diverged"] == 1
    assert document["status"]["ok"] == (frame["status"] == "ok").sum()
    assert "sweep unstable: 4 runs" in capsys.readouterr().out
    # The same --out again without --resume is refused, with a one-line error.
    assert main(["sweep", str(path), "--workers", "1", "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.slow
def test_a_killed_worker_leaves_every_row_exactly_once(cluster, tmp_path):
    spec = SweepSpec.from_dict(LONG)
    out = tmp_path / "out"
    victim = cluster["workers"][0]
    holder = {}
    with Client(cluster["address"]) as client:
        thread = threading.Thread(target=lambda: holder.update(
            frame=apfc.sweep(spec, client, out=out, progress=False)))
        thread.start()
        deadline = time.monotonic() + 120
        # Kill the worker once it has delivered a batch, so that it dies mid-sweep.
        while time.monotonic() < deadline:
            parts = _part_rows(out)
            if parts["worker"].str.endswith(f":{victim.pid}").any():
                break
            time.sleep(0.02)
        os.kill(victim.pid, signal.SIGKILL)
        done_at_kill = len(_part_rows(out))
        thread.join(timeout=240)
    assert not thread.is_alive()
    assert victim.wait(timeout=10) == -signal.SIGKILL
    assert done_at_kill < len(spec.runs())  # the kill came mid-sweep
    frame = holder["frame"]
    ids = [r.run_id for r in spec.runs()]
    assert list(frame["run_id"]) == ids and (frame["status"] == "ok").all()
    parts = _part_rows(out)
    assert sorted(parts["run_id"]) == sorted(ids)  # every row exactly once on disk too
    survivor = cluster["workers"][1].pid
    late = parts[~parts["worker"].str.endswith(f":{victim.pid}")]
    assert len(late) > 0 and late["worker"].str.endswith(f":{survivor}").all()


@pytest.mark.slow
def test_a_killed_client_is_completed_by_resume_without_rerunning_done_rows(cluster, tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(_toml(LONG))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "apfc.cli", "sweep", str(path), "--scheduler",
               cluster["address"], "--out", str(out)]
    client = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env={**os.environ, "CI": "true"})
    start = time.monotonic()
    while time.monotonic() < start + 120 and len(_part_rows(out)) < 4:
        time.sleep(0.02)
    waited = time.monotonic() - start
    client.send_signal(signal.SIGKILL)
    assert client.wait(timeout=10) == -signal.SIGKILL
    before = {p.name: p.read_bytes() for p in (out / "parts").glob("*.parquet")}
    done = set(_part_rows(out)["run_id"])
    total = len(SweepSpec.from_toml(path).runs())
    # killed mid-sweep; the message says which way the timing broke it, if it did (this
    # test has failed once under heavy load, without a message kept)
    assert 4 <= len(done) < total, (f"{len(done)} of {total} runs were done when the client "
                                    f"was killed, {waited:.1f} s after it started")
    assert not (out / "results.parquet").exists()

    summary = tmp_path / "resume.json"
    assert main(["sweep", str(path), "--scheduler", cluster["address"], "--out", str(out),
                 "--resume", "--json", str(summary)]) == 0
    report = json.loads(summary.read_text())
    assert report["ran"] == total - len(done) and report["skipped_done"] == len(done)
    # The old part files are untouched, and no new part repeats a done run.
    for name, content in before.items():
        assert (out / "parts" / name).read_bytes() == content
    parts = _part_rows(out)
    new = parts[~parts["part"].isin(before)]
    assert not set(new["run_id"]) & done
    assert sorted(parts["run_id"]) == sorted(r.run_id for r in SweepSpec.from_toml(path).runs())
    frame = pd.read_parquet(out / "results.parquet")
    assert frame["run_id"].is_unique and len(frame) == total and (frame["status"] == "ok").all()


def _toml(document: dict) -> str:
    """A small TOML writer for these specs (flat keys, one [set] table, [[axes]])."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + "}"
        return repr(v)

    lines = [f"{k} = {value(v)}" for k, v in document.items() if k not in ("set", "axes")]
    if "set" in document:
        lines += ["[set]"] + [f'"{k}" = {value(v)}' for k, v in document["set"].items()]
    for axis in document.get("axes", []):
        lines += ["[[axes]]"] + [f"{k} = {value(v)}" for k, v in axis.items()]
    return "\n".join(lines) + "\n"


def test_the_bench_sweep_section_measures_serial_and_parallel_time_in_one_run():
    from apfc.studies import bench

    figures = bench.bench_sweep(runs=12, workers=2, serial_runs=4)
    assert figures["runs"] == 12 and figures["ok"] == 12 and figures["serial_ok"] == 4
    assert figures["workers"] == 2
    assert figures["efficiency"] == pytest.approx(
        figures["serial_s"] / (2 * figures["compute_wall_s"]))
    assert figures["efficiency_incl_start"] == pytest.approx(
        figures["serial_s"] / (2 * figures["wall_s"]))
    assert 0 < figures["cluster_start_s"] < figures["wall_s"]
    assert 0 < figures["busy_share"] <= 1  # the runs' time fits in the workers' time
    assert figures["serial_run_ms"] == pytest.approx(1e3 * figures["serial_s"] / 12)
    assert figures["efficiency_bound"] == pytest.approx(1 / figures["parallel_slowdown"])
    assert figures["efficiency_vs_bound"] == pytest.approx(
        figures["efficiency"] / figures["efficiency_bound"])
    assert figures["cpu_efficiency"] == pytest.approx(
        figures["serial_cpu_ms"] / figures["worker_cpu_ms"])
    assert "12 adaptive runs" in bench.format_sweep(figures)
    # The legacy sweep: the same engine and batching, only the plant step differs; the
    # sweeps run shipped, legacy, legacy, shipped, and the ratios are of the two of each.
    assert figures["legacy_ok"] == 12 and figures["legacy_batch_size"] == figures["batch_size"]
    assert figures["shipped_walls_s"][0] == figures["wall_s"]
    assert len(figures["shipped_walls_s"]) == len(figures["legacy_walls_s"]) == 2
    assert figures["shipped_wall_s"] == pytest.approx(np.mean(figures["shipped_walls_s"]))
    assert figures["legacy_wall_s"] == pytest.approx(np.mean(figures["legacy_walls_s"]))
    assert figures["worker_cpu_vs_legacy_step"] == pytest.approx(
        figures["shipped_worker_cpu_ms"] / figures["legacy_worker_cpu_ms"])
    assert figures["wall_vs_legacy_step"] == pytest.approx(
        figures["shipped_wall_s"] / figures["legacy_wall_s"])
    # and both steps' batches alternating on one cluster
    assert figures["interleaved_cpu_vs_legacy_step"] == pytest.approx(
        figures["interleaved_shipped_cpu_ms"] / figures["interleaved_legacy_cpu_ms"])
    assert "alternating on one cluster" in bench.format_legacy_sweep(figures)


def test_an_unreachable_scheduler_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    import socket

    # Dask retries the refused connection until the timeout: 1 s of it gives the same
    # error as the default 10 s (the test took the whole 10 s).
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", "1s")

    with socket.socket() as probe:  # a loopback port that nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    path = tmp_path / "small.toml"
    path.write_text(_toml(SMALL))
    assert main(["sweep", str(path), "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert "cannot reach the Dask scheduler" in error and error.count("\n") == 1


def test_resume_retries_error_rows_and_keeps_diverged_ones(tmp_path):
    """A row whose status is "error" (its worker died, say) is not done: --resume runs it
    again, and the retried row replaces it; a "diverged" row is a result and stays."""
    import pyarrow.parquet as pq

    spec = SweepSpec.from_dict(SMALL)
    out = tmp_path / "out"
    first = apfc.sweep(spec, workers=1, out=out, progress=False)
    assert (first["status"] == "ok").all()
    errored, diverged = first["run_id"].iloc[2], first["run_id"].iloc[5]
    for part in (out / "parts").glob("*.parquet"):  # as if those two runs had failed
        table = pq.read_table(part)
        rows = table.to_pylist()
        for row in rows:
            if row["run_id"] == errored:
                row.update(status="error", message="KilledWorker: the worker died", E_A=None)
            if row["run_id"] == diverged:
                row.update(status="diverged", message="SimulationDiverged: (marked)", E_A=None)
        pq.write_table(table.from_pylist(rows, schema=table.schema), part)
    report: dict = {}
    second = apfc.sweep(spec, workers=1, out=out, resume=True, progress=False, report=report)
    assert report["ran"] == 1 and report["skipped_done"] == len(first) - 1
    assert list(second["run_id"]) == list(first["run_id"])
    by_id = second.set_index("run_id")
    assert by_id.loc[errored, "status"] == "ok"
    assert by_id.loc[errored, "E_A"] == first.set_index("run_id").loc[errored, "E_A"]
    assert by_id.loc[diverged, "status"] == "diverged"  # not run again
    assert pd.read_parquet(out / "results.parquet")["run_id"].is_unique
    # A third resume finds everything done: the retried row wins over the old error row.
    third = apfc.sweep(spec, workers=1, out=out, resume=True, progress=False, report=report)
    assert report["ran"] == 0 and third.set_index("run_id").loc[errored, "status"] == "ok"


@pytest.mark.slow
def test_forked_and_spawned_local_workers_give_the_same_rows():
    """The LocalCluster's workers come from a fork server on Linux (they inherit the
    imports; None is that method); forked and spawned ones give the same rows, bit for bit.
    A bad start method is a one-line ValueError."""
    from apfc.sweep import engine

    spec = SweepSpec.from_dict({**SMALL, "controllers": ["adaptive_paper"]})
    frames = {}
    for method in (None, "fork", "spawn"):
        with engine.local_cluster(1, method) as cluster, Client(cluster) as client:
            frames[method] = apfc.sweep(spec, client, progress=False)
    columns = ["run_id", "status", "E_A", "friction_share", "m_hat", "I_hat"]
    pd.testing.assert_frame_equal(frames[None][columns], frames["spawn"][columns])
    pd.testing.assert_frame_equal(frames["fork"][columns], frames["spawn"][columns])
    assert (frames[None]["status"] == "ok").all()
    from multiprocessing import forkserver  # the default started the server, with apfc's
    assert set(engine.FORK_SERVER_PRELOAD) <= set(forkserver._forkserver._preload_modules)
    with pytest.raises(ValueError, match="start_method must be fork, spawn or forkserver"):
        engine.local_cluster(1, "thread")


def test_a_batch_where_one_run_raises_keeps_the_others_rows(monkeypatch, tmp_path):
    """One run of a batch raising (not diverging) is an "error" row naming the exception;
    the batch's other runs are the rows they give in batches of their own; the store keeps
    the error row, and a resume (the run working again) runs only that run. The engine runs
    on an in-process Dask cluster here, so that the patched simulate is the workers' too."""
    import apfc.simulation
    from apfc.sweep import engine

    spec = SweepSpec.from_dict({**SMALL, "controllers": ["adaptive_paper"], "batch_size": 3})
    runs = spec.runs()
    alone = {run.run_id: engine.run_batch(spec, [run])[0] for run in runs}
    simulate_now = apfc.simulation.simulate
    victim = spec.scenario(runs[1].values)

    def flaky(scenario, controller, plant=None):
        if scenario.model_dump() == victim.model_dump():
            raise RuntimeError("the run broke")
        return simulate_now(scenario, controller, plant)

    monkeypatch.setattr(apfc.simulation, "simulate", flaky)
    rows = engine.run_batch(spec, runs[:3])
    assert [r["run_id"] for r in rows] == [r.run_id for r in runs[:3]]
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert rows[1]["message"] == "RuntimeError: the run broke" and np.isnan(rows[1]["E_A"])
    columns = ["E_A", "E_A_per_joint", "friction_share", "m_hat"]
    for got in (rows[0], rows[2]):
        assert {k: got[k] for k in columns} == {k: alone[got["run_id"]][k] for k in columns}

    out = tmp_path / "out"
    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address=None) as client:
        first = apfc.sweep(spec, client, out=out, progress=False)
        assert list(first["status"]) == ["ok", "error"] + ["ok"] * (len(runs) - 2)
        assert len(_part_rows(out)) == len(runs)
        monkeypatch.setattr(apfc.simulation, "simulate", simulate_now)
        report: dict = {}
        second = apfc.sweep(spec, client, out=out, resume=True, progress=False, report=report)
    assert report["ran"] == 1 and report["skipped_done"] == len(runs) - 1
    assert (second["status"] == "ok").all()
    assert second["E_A"].tolist() == [alone[r.run_id]["E_A"] for r in runs]


def test_a_run_whose_plant_missed_its_tolerance_is_counted_and_said(tmp_path, capsys):
    """Each row counts the substeps whose plant missed timing.plant_tolerance
    (docs/method.md §2.1): none at 1e3 rad, every one (SHORT / 1 ms) at 1e-14, where no
    split can meet it; the summary names the runs that missed."""
    spec = dict(SMALL, controllers=["pid"],
                axes=[{"name": "tolerance", "path": "timing.plant_tolerance",
                       "values": [1e3, 1e-14]}])
    spec.pop("name")
    path = tmp_path / "tolerance.toml"
    path.write_text(_toml(spec))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--workers", "1", "--out", str(out)]) == 0
    missed = pd.read_parquet(out / "results.parquet").set_index("tolerance")[
        "plant_tolerance_missed"]
    assert missed[1e3] == 0 and missed[1e-14] == round(SHORT / 1e-3)
    assert ("pid/pinocchio: in 1 run(s) the plant missed its plant_tolerance"
            in capsys.readouterr().out)
