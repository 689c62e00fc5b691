"""A campaign on an existing dask cluster: a real ``dask scheduler`` and ``dask worker``
processes, started here, and ``uavfleet campaign`` (a subprocess) pointed at them by
``UAVFLEET_SCHEDULER``, unchanged. The rows are the same as on a local cluster of one
worker and as the same runs flown one after the other in this process, in an uncertain
world (wind with gusts, navigation noise, message loss) where the seed matters.

Every wait is on readiness (the scheduler's file, the workers registered, the processes'
exit); the guards only catch a hang (a loaded machine takes tens of seconds to start a
dask worker, and its first run compiles the kernels)."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from uavfleet.campaign import execute_run, load_campaign, run_campaign

distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).parent.parent
SRC = str(ROOT / "src")
GUARD_S = 600.0
CLI = [sys.executable, "-c", "from uavfleet.cli import main; main()"]
NOISY = {"assignment_ms_max", "wall_s"}  # wall-clock figures: not part of the result
SPEC = {
    "name": "external",
    "runs": [
        {
            "generate": {"uavs": 2, "tasks": 3, "obstacles": 2, "popups": 0, "seed": 5},
            "id": "gen",
            "seeds": {"count": 5},
            "algorithms": ["negotiation", "hungarian"],
            "overrides": {
                "sim.t_max_s": 120,
                "environment": {
                    "wind": {"speed_mps": 1.0, "from_deg": 270, "gust_mps": 0.5},
                    "navigation": {"position_sigma_m": 0.5},
                    "comms": {"loss": 0.1, "latency_s": 0.1},
                },
            },
        }
    ],
}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"] = "False"
    env.pop("UAVFLEET_SCHEDULER", None)
    return env


def _dask() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    if not exe.exists():
        pytest.skip("no dask command next to this Python")
    return [str(exe)]


def _stop(p: subprocess.Popen[bytes]) -> None:
    if p.poll() is None:
        p.terminate()
        try:
            p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=60)


@pytest.fixture(scope="module")
def external(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The address of a scheduler with two single-threaded worker processes."""
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    procs: list[subprocess.Popen[bytes]] = []
    log = (d / "dask.log").open("wb")
    try:
        quiet: dict[str, Any] = {"env": _env(), "stdout": log, "stderr": subprocess.STDOUT}
        cmd = [*_dask(), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
        procs.append(subprocess.Popen([*cmd, "--scheduler-file", str(sched_file)], **quiet))
        deadline = time.monotonic() + GUARD_S
        address = None
        while address is None:
            assert procs[0].poll() is None, (d / "dask.log").read_text()
            assert time.monotonic() < deadline, "no scheduler file"
            try:
                address = json.loads(sched_file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.1)
        cmd = [*_dask(), "worker", "--scheduler-file", str(sched_file), "--nworkers", "2"]
        cmd += ["--nthreads", "1", "--no-dashboard", "--local-directory", str(d)]
        procs.append(subprocess.Popen(cmd, **quiet))
        with distributed.Client(address, timeout=GUARD_S) as c:
            c.wait_for_workers(2, timeout=GUARD_S)
        yield address
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as f:
        return [{k: v for k, v in r.items() if k not in NOISY} for r in csv.DictReader(f)]


def _as_csv(rows: Any) -> list[dict[str, str]]:
    return [{k: "" if v is None else str(v) for k, v in r.items() if k not in NOISY} for r in rows]


def test_campaign_runs_unchanged_on_an_external_cluster(external: str, tmp_path: Path) -> None:
    spec_path = tmp_path / "campaign.yaml"
    spec_path.write_text(yaml.safe_dump(SPEC), encoding="utf-8")
    out = tmp_path / "out"
    env = _env()
    env["UAVFLEET_SCHEDULER"] = external
    cmd = [*CLI, "campaign", str(spec_path), "--out", str(out), "-q", "--no-report"]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=GUARD_S, check=False)
    assert p.returncode == 0, p.stderr
    got = _rows(out / "campaign.csv")
    spec = load_campaign(spec_path)
    assert [r["id"] for r in got] == [r.id for r in spec.runs]
    for r in spec.runs:  # the workers wrote each run's directory where the client asked
        assert (out / r.id / "summary.json").is_file()

    # the oracle: the same runs flown one after the other in this process
    loop = [execute_run(r, str(tmp_path / "loop")) for r in spec.runs]
    assert got == _as_csv(loop)
    # and a local cluster of one worker, with one run per dask task
    one = run_campaign(spec, tmp_path / "one", workers=1, batch=1)
    assert got == _as_csv(one.rows)

    # the uncertain world is on, and the seed matters
    assert all(r["status"] == "ok" for r in got)
    assert {r["comms_loss"] for r in got} == {"0.1"}
    assert sum(int(r["messages_lost"]) for r in got) > 0
    neg = [r for r in got if r["algorithm"] == "negotiation"]
    assert len({(r["makespan_s"], r["min_separation_m"]) for r in neg}) > 1
    shutil.rmtree(tmp_path / "loop")


def test_the_cli_names_an_external_scheduler_that_is_not_there(tmp_path: Path) -> None:
    spec_path = tmp_path / "campaign.yaml"
    spec_path.write_text(yaml.safe_dump(SPEC), encoding="utf-8")
    cmd = [*CLI, "campaign", str(spec_path), "--out", str(tmp_path / "out")]
    cmd += ["--scheduler", "tcp://127.0.0.1:9"]
    p = subprocess.run(
        cmd, env=_env(), capture_output=True, text=True, timeout=GUARD_S, check=False
    )
    assert p.returncode == 2, p.stderr
    assert "scheduler: cannot connect to 'tcp://127.0.0.1:9'" in p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "out").exists()
