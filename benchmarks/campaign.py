"""Campaign throughput: runs per second for a 1000-run campaign of short missions.

One small generated mission (2 UAVs, 2 tasks, 1 obstacle, 10 % message loss on the
negotiation) flown with 1000 seeds, each run writing its run directory as a campaign does.
Rows: a plain loop in this process (``execute_run`` one after the other: the floor), then
``run_campaign`` on a LocalCluster of 1 and 2 worker processes, with one dask task per run
(``batch 1``, the campaign before batching; ``--no-per-task`` leaves it out) and with the
default batches, then on an existing cluster: a ``dask scheduler`` and a ``dask worker
--nworkers 2`` started as processes, the campaign given only their address (as
``UAVFLEET_SCHEDULER`` does). The cluster is started and every worker (and this process)
has flown one run before the clock starts (start-up and warm-up, mostly imports and
compiled kernels, are printed apart). ``rows`` says whether the campaign's rows equal the
plain loop's (every column but the wall-clock ones): they must, whatever the workers. ``overhead ms/run``: the
campaign's wall time per run minus the plain loop's, times the workers (what each run costs
beyond its own work); on a shared machine read the ratios, not the milliseconds.

Run: ``make bench`` or ``.venv/bin/python benchmarks/campaign.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from uavfleet.campaign import WORKER_CONFIG, execute_run, parse_campaign, run_campaign
from uavfleet.world import Scenario

GEN = {"uavs": 2, "tasks": 2, "obstacles": 1, "popups": 0, "seed": 1, "area": [0, 0, 40, 40]}
OVERRIDES = {"sim.t_max_s": 30, "environment.comms": {"loss": 0.1, "latency_s": 0.1}}


def spec(runs: int) -> object:
    return parse_campaign(
        {
            "name": "bench",
            "runs": [{"generate": GEN, "seeds": {"count": runs}, "overrides": OVERRIDES}],
        }
    )


NOISY = {"assignment_ms_max", "wall_s"}


def same_rows(a: Any, b: Any) -> str:
    strip = [[{k: v for k, v in r.items() if k not in NOISY} for r in rows] for rows in (a, b)]
    return "same" if strip[0] == strip[1] else "DIFFER"


@contextmanager
def external_cluster(tmp: Path, workers: int) -> Iterator[str]:
    """A ``dask scheduler`` and a ``dask worker --nworkers N`` as processes: the address."""
    import distributed

    dask_exe = str(Path(sys.executable).with_name("dask"))
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED="False")
    src = str(Path(__file__).resolve().parent.parent / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    sched = tmp / "scheduler.json"
    quiet: dict[str, Any] = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler_cmd = [dask_exe, "scheduler", "--host", "127.0.0.1", "--port", "0"]
    scheduler_cmd += ["--no-dashboard", "--scheduler-file", str(sched)]
    worker_cmd = [dask_exe, "worker", "--scheduler-file", str(sched), "--nworkers", str(workers)]
    worker_cmd += ["--nthreads", "1", "--no-dashboard", "--local-directory", str(tmp)]
    procs = [subprocess.Popen(scheduler_cmd, **quiet)]
    try:
        while not sched.exists() or not sched.read_text().strip():
            if procs[0].poll() is not None:
                raise RuntimeError("dask scheduler exited")
            time.sleep(0.1)
        address = json.loads(sched.read_text())["address"]
        procs.append(subprocess.Popen(worker_cmd, **quiet))
        with distributed.Client(address) as c:
            c.wait_for_workers(workers, timeout=600)
        yield address
    finally:
        for proc in reversed(procs):
            proc.terminate()
            proc.wait(timeout=60)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument(
        "--no-per-task", action="store_true", help="Leave out the one-task-per-run rows."
    )
    ap.add_argument("--no-external", action="store_true", help="Leave out the external cluster.")
    args = ap.parse_args()
    import dask
    import distributed

    if "environment" not in {f.name for f in dataclasses.fields(Scenario)}:
        OVERRIDES.pop("environment.comms")  # a uavfleet without disturbances
    sp = spec(args.runs)
    tmp = Path(tempfile.mkdtemp(prefix="bench-campaign-"))
    print(f"{args.runs} runs of one generated mission (2 UAVs, 2 tasks, 1 obstacle)")
    print(
        f"{'mode':<22} {'workers':>7} {'batch':>6} {'wall s':>8} {'runs/s':>7} {'overhead ms/run':>16} {'failed':>6} {'rows':>6}"
    )
    try:
        warm = sp.runs[0]  # type: ignore[attr-defined]
        execute_run(warm, str(tmp / "warm"))  # imports and compiled kernels, as on a worker
        t0 = time.perf_counter()
        rows = [execute_run(r, str(tmp / "loop")) for r in sp.runs]  # type: ignore[attr-defined]
        loop_s = time.perf_counter() - t0
        failed = sum(r["status"] != "ok" for r in rows)
        n = args.runs
        print(
            f"{'plain loop':<22} {1:>7} {'-':>6} {loop_s:>8.1f} {n / loop_s:>7.1f} {0.0:>16.1f} {failed:>6} {'-':>6}"
        )

        def timed(label: str, workers: int, batch: int | None, client: Any) -> None:
            out = tmp / f"{label}-w{workers}-b{batch}".replace(" ", "_")
            t0 = time.perf_counter()
            res = run_campaign(sp, out, scheduler=client, batch=batch)  # type: ignore[arg-type]
            wall = time.perf_counter() - t0
            over = (wall * workers - loop_s) / n * 1e3
            print(
                f"{label:<22} {workers:>7} {batch or 'auto':>6} {wall:>8.1f} "
                f"{n / wall:>7.1f} {over:>16.1f} {len(res.failed):>6} {same_rows(rows, res.rows):>6}",
                flush=True,
            )
            shutil.rmtree(out, ignore_errors=True)

        for workers in (1, 2):
            t0 = time.perf_counter()
            with dask.config.set(WORKER_CONFIG):
                cluster = distributed.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            client = distributed.Client(cluster)
            client.run(execute_run, warm, str(tmp / "warm"))  # every worker warm
            start_s = time.perf_counter() - t0
            try:
                for batch in (None,) if args.no_per_task else (1, None):
                    label = "one task per run" if batch == 1 else "batched (default)"
                    timed(label, workers, batch, client)
            finally:
                client.close()
                cluster.close()
            print(f"  (cluster of {workers} started and warmed up in {start_s:.1f} s)")
        if not args.no_external:
            t0 = time.perf_counter()
            (tmp / "ext").mkdir()
            with external_cluster(tmp / "ext", 2) as address:
                with distributed.Client(address) as client:
                    client.run(execute_run, warm, str(tmp / "warm"))
                start_s = time.perf_counter() - t0
                timed("external cluster", 2, None, address)
            print(f"  (dask scheduler + dask worker --nworkers 2 up and warm in {start_s:.1f} s)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
