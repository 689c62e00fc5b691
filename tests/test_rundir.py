"""Run directories are replaced whole (issue #11 "Outputs"): after a run, a crash or a kill
at any point of the write phase, ``--out`` holds the previous run or the new one, byte for
byte, with no file of another run; an unusable ``--out`` is refused before simulating."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from uavfleet import api
from uavfleet.cli.app import run as cli
from uavfleet.errors import InputError
from uavfleet.sim.rundir import check_out_dir, staged_run_dir

ROOT = Path(__file__).resolve().parents[1]

SCENARIO = {
    "schema_version": 1,
    "name": "short",
    "margin_m": 1.0,
    "obstacles": [{"id": "o", "polygon": [[10, -5], [14, -5], [14, 5], [10, 5]]}],
    "uavs": [{"id": "u1", "position": [0, 0], "heading_deg": 0, "speed_mps": 5}],
    "tasks": [{"id": "t1", "position": [25, 0]}],
    "sim": {"dt_s": 0.2, "t_max_s": 30},
}


def snapshot(d: Path) -> dict[str, bytes]:
    """Every file below ``d`` (relative path -> bytes)."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def deterministic(files: dict[str, bytes]) -> dict[str, object]:
    """``files`` without the measured wall-clock figures (``*_ms`` keys, ``wall_s``)."""
    out: dict[str, object] = {}
    for name, data in files.items():
        if name == "summary.json":
            s = json.loads(data)
            out[name] = {k: v for k, v in s.items() if not k.endswith("_ms") and k != "wall_s"}
        elif name == "events.jsonl":
            out[name] = [
                {k: v for k, v in json.loads(line).items() if not k.endswith("_ms")}
                for line in data.decode().splitlines()
            ]
        else:
            out[name] = data
    return out


def kill_points(n: int) -> list[int]:
    """Where to kill among ``n`` write points: all of the last 8 (the swap and the
    clean-up) and 6 spread over the writes before them."""
    tail = list(range(max(1, n - 7), n + 1))
    head = sorted({1 + (i * (n - 9)) // 5 for i in range(6)} - set(tail)) if n > 8 else []
    return [k for k in head if k >= 1] + tail


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("sc") / "short.yaml"
    p.write_text(yaml.safe_dump(SCENARIO), encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def other_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Another mission (the task elsewhere): every file of its run differs."""
    p = tmp_path_factory.mktemp("sc") / "other.yaml"
    p.write_text(
        yaml.safe_dump({**SCENARIO, "tasks": [{"id": "t1", "position": [25, 9]}]}),
        encoding="utf-8",
    )
    return p


def test_a_second_run_leaves_no_file_of_the_first(scenario_file: Path, tmp_path: Path):
    out = tmp_path / "run"
    assert cli(["run", str(scenario_file), "--out", str(out), "--quiet", "--seed", "1"]) == 0
    (out / "report.html").write_text("old report", encoding="utf-8")
    (out / "animation.gif").write_bytes(b"GIF89a old")
    assert cli(["run", str(scenario_file), "--out", str(out), "--quiet", "--no-picture"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["events.jsonl", "scenario.yaml", "summary.json", "trajectory.csv"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left


def test_a_failure_inside_the_write_leaves_the_old_run(tmp_path: Path):
    trace = api.simulate(api.parse_scenario(SCENARIO))
    out = tmp_path / "run"
    api.write_outputs(trace, out, picture=False)
    before = snapshot(out)
    with pytest.raises(RuntimeError), staged_run_dir(out) as stage:
        (stage / "trajectory.csv").write_text("half", encoding="utf-8")
        raise RuntimeError("disk on fire")
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize(
    "bad",
    ["/proc/uavfleet-x", "FILE/x", "/dev/full/x", "FILE", "NONRUN"],
)
def test_an_unusable_out_is_refused_before_simulating(
    bad: str, scenario_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
):
    f = tmp_path / "FILE"
    f.write_text("x", encoding="utf-8")
    (tmp_path / "NONRUN").mkdir()
    (tmp_path / "NONRUN" / "thesis.tex").write_text("precious", encoding="utf-8")
    out = bad if bad.startswith("/") else str(tmp_path / bad)

    def boom(*a: object, **k: object) -> None:
        raise AssertionError("simulated before checking --out")

    monkeypatch.setattr(api, "simulate", boom)
    assert cli(["run", str(scenario_file), "--out", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "internal error" not in err
    assert (tmp_path / "NONRUN" / "thesis.tex").read_text(encoding="utf-8") == "precious"
    with pytest.raises(InputError):
        check_out_dir(out)


KILLER = textwrap.dedent(
    """
    import os, signal, sys
    kill_at, count, armed = int(sys.argv[1]), [0], [False]
    WRITE = os.O_WRONLY | os.O_RDWR | os.O_CREAT

    def hook(event, args):
        if not armed[0]:
            return
        if event == "open":
            mode, flags = args[1], args[2]
            hit = (mode is not None and any(c in mode for c in "wax+")) or (
                mode is None and isinstance(flags, int) and flags & WRITE
            )
        else:
            hit = event in (
                "os.rename", "os.replace", "os.remove", "os.rmdir", "os.mkdir",
                "shutil.rmtree", "os.chmod", "ctypes.call_function",
            )
        if hit:
            count[0] += 1
            if count[0] == kill_at:
                os.kill(os.getpid(), signal.SIGKILL)

    from uavfleet import api
    write = api.write_outputs

    def armed_write(*a, **k):
        armed[0] = True
        try:
            return write(*a, **k)
        finally:
            armed[0] = False
            print("POINTS", count[0], file=sys.stderr)

    api.write_outputs = armed_write
    sys.addaudithook(hook)
    from uavfleet.cli.app import run
    sys.exit(run(sys.argv[2:]))
    """
)


def _run_killed(
    kill_at: int, scenario_file: Path, out: Path, seed: int
) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-c", KILLER, str(kill_at), "run", str(scenario_file), "--out",
         str(out), "--quiet", "--seed", str(seed)],
        env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip


def test_sigkill_at_every_point_of_the_write_phase(
    scenario_file: Path, other_file: Path, tmp_path: Path
):
    pytest.importorskip("matplotlib")
    # the two runs as they are written whole
    ref_old, ref_new = tmp_path / "old", tmp_path / "new"
    first = _run_killed(0, scenario_file, ref_old, 1)
    assert first.returncode == 0, first.stderr
    done = _run_killed(0, other_file, ref_new, 2)
    assert done.returncode == 0, done.stderr
    points = int(done.stderr.split("POINTS")[-1].split()[0])
    assert points >= 6  # files, renames, clean-up: the phase is really instrumented
    old, new = snapshot(ref_old), snapshot(ref_new)
    assert set(old) == set(new) and all(old[f] != new[f] for f in old)
    outcomes = set()
    for k in kill_points(points):
        work = tmp_path / f"k{k}"
        work.mkdir()
        out = work / "run"
        shutil.copytree(ref_old, out)
        (out / "report.html").write_text("report of the old run", encoding="utf-8")
        before = snapshot(out)
        res = _run_killed(k, other_file, out, 2)
        assert res.returncode == -signal.SIGKILL, (k, res.returncode, res.stderr)
        got = snapshot(out) if out.is_dir() else {}
        if got == before:
            outcomes.add("old")
        else:
            assert set(got) == set(new), f"kill at write point {k}: files {sorted(got)}"
            want = deterministic(new)
            assert deterministic(got) == want, f"kill at write point {k}: a mixed run directory"
            outcomes.add("new")
        # nothing visible besides the run directory (hidden staging may remain)
        assert [p.name for p in work.iterdir() if not p.name.startswith(".")] == ["run"]
    assert outcomes == {"old", "new"}
