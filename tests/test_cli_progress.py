"""Progress of long commands: measured against the work, plain lines off a terminal (no
carriage returns, no escape codes), one line redrawn in place on a terminal.

The command-line checks run the real ``uavfleet`` in a subprocess, once with stderr a pipe
and once with stderr a pseudo-terminal (``os.openpty``), and wait for the process to end
(no wall-clock assertion)."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from uavfleet.cli.progress import STEPS, Progress
from uavfleet.scenario import scenario_to_yaml
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.trace import write_run
from uavfleet.viz.synthetic import synthetic_trace

ESCAPE = re.compile(r"\x1b\[")
LINE = re.compile(
    r"^(?P<label>.+?): (?P<done>\d+)/(?P<total>\d+) (?P<unit>\w[\w-]*) \((?P<pct>\d+) %\)"
)


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _plain(stream: io.StringIO) -> list[str]:
    text = stream.getvalue()
    assert "\r" not in text and not ESCAPE.search(text)
    assert text.endswith("\n")
    return text.splitlines()


@settings(max_examples=60, deadline=None)
@given(
    total=st.integers(0, 500),
    steps=st.lists(st.integers(0, 40), max_size=60),
    grow=st.integers(0, 20),
)
@example(total=200, steps=[39, 40, 40, 40, 40], grow=0)  # 199 of 200 printed as 100 %
def test_plain_lines_follow_the_work(total: int, steps: list[int], grow: int) -> None:
    """Off a terminal: a first line, at most one per tenth of the work, a last line; the
    counts never go backwards and the last line carries the work done and the time."""
    out = io.StringIO()
    done = 0
    with Progress("drawing", total, "frames", stream=out) as bar:
        for i, s in enumerate(steps):
            done = min(done + s, total + grow)
            bar.update(done, total + grow if i == len(steps) // 2 else None)
    lines = _plain(out)
    assert 2 <= len(lines) <= STEPS + 1
    parsed = [LINE.match(line) for line in lines]
    assert all(parsed), lines
    dones = [int(m["done"]) for m in parsed if m]
    pcts = [int(m["pct"]) for m in parsed if m]
    assert dones == sorted(dones) and dones[0] == 0
    assert pcts[:-1] == sorted(pcts[:-1]) and all(p < 100 for p in pcts[1:-1])
    assert lines[-1].endswith(tuple(f"done in 0:{s:02d}" for s in range(60)))
    assert all(m and m["label"] == "drawing" and m["unit"] == "frames" for m in parsed)
    final_total = total + grow if steps else total
    last = parsed[-1]
    assert last and int(last["total"]) == final_total
    assert int(last["done"]) == min(done, final_total)


def test_plain_lines_one_per_tenth() -> None:
    out = io.StringIO()
    with Progress("runs", 100, "runs", stream=out) as bar:
        for i in range(1, 101):
            bar.update(i)
    lines = _plain(out)
    pcts = [int(m["pct"]) for m in map(LINE.match, lines) if m]
    assert pcts == [0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
    assert "done in" in lines[-1] and "done in" not in "".join(lines[:-1])


def test_terminal_line_is_redrawn_in_place() -> None:
    out = _Tty()
    with Progress("animating", 4, "frames", stream=out, min_interval_s=0.0) as bar:
        for i in range(1, 5):
            bar.update(i)
    text = out.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")  # one line, ended once
    draws = text.rstrip("\n").split("\r")[1:]
    assert len(draws) == 6  # the start, four frames, the end
    assert "[" + "-" * 24 + "]" in draws[0] and "0/4 frames" in draws[0]
    assert "[" + "#" * 24 + "]" in draws[-1] and "4/4 frames (100 %)" in draws[-1]
    counts = [d.split("] ")[1].split(" frames")[0] for d in draws]
    assert counts == ["0/4", "1/4", "2/4", "3/4", "4/4", "4/4"]


def test_hidden_writes_nothing_and_errors_end_the_line() -> None:
    out = io.StringIO()
    with Progress("x", 3, "runs", stream=out, hidden=True) as bar:
        bar.update(2)
    assert out.getvalue() == ""
    tty = _Tty()
    with pytest.raises(RuntimeError), Progress("x", 3, "runs", stream=tty) as bar:
        bar.update(1)
        raise RuntimeError("boom")
    assert tty.getvalue().endswith("\n") and "done in" not in tty.getvalue()


def test_fraction_only_and_no_work() -> None:
    out = io.StringIO()
    with Progress("paper_simulation", 1.0, "", stream=out) as bar:
        bar.update(0.55, detail="writing the run")
    lines = _plain(out)
    assert lines[0] == "paper_simulation: 0 %"
    assert lines[1].startswith("paper_simulation: 55 % writing the run")
    assert lines[-1].startswith("paper_simulation: 55 % writing the run done in")
    empty = io.StringIO()
    with Progress("nothing", 0, "tasks", stream=empty):
        pass
    assert _plain(empty)[-1].startswith("nothing: 0/0 tasks (100 %) done in")


# -- the real command, in a subprocess ------------------------------------------------


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("progress")
    (d / "s.yaml").write_text(scenario_to_yaml(generate_scenario(2, 4, 2, 0, seed=5)))
    write_run(synthetic_trace(), d / "run")
    return d


def _command(args: list[str]) -> list[str]:
    return [sys.executable, "-m", "uavfleet.cli", *args]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parent.parent / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("COLUMNS", None)
    return env


def _through_pipe(args: list[str], cwd: Path) -> tuple[str, str]:
    p = subprocess.run(
        _command(args), cwd=cwd, env=_env(), capture_output=True, text=True, check=False
    )
    assert p.returncode == 0, p.stderr
    return p.stdout, p.stderr


def _through_pty(args: list[str], cwd: Path) -> tuple[str, str]:
    """stderr on a pseudo-terminal, stdout a pipe; read the terminal until the process
    has ended and closed it."""
    master, slave = os.openpty()
    try:
        p = subprocess.Popen(
            _command(args), cwd=cwd, env=_env(), stdout=subprocess.PIPE, stderr=slave
        )
    finally:
        os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the other side is closed
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    out = p.stdout.read().decode() if p.stdout else ""
    assert p.wait() == 0
    if p.stdout:
        p.stdout.close()
    return out, b"".join(chunks).decode()


CASES = {
    "run": (["run", "s.yaml", "--out", "r", "--no-picture"], "tasks"),
    "animate": (["animate", "run", "--out", "a.gif", "--max-frames", "5"], "frames"),
    "report": (["report", "run", "--no-animation"], "parts"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_pipe_gets_plain_lines(inputs: Path, name: str) -> None:
    args, unit = CASES[name]
    out, err = _through_pipe(args, inputs)
    assert "\r" not in err and not ESCAPE.search(err)
    assert "\r" not in out and not ESCAPE.search(out)
    lines = [line for line in err.splitlines() if f" {unit} (" in line]
    assert len(lines) >= 2, err
    parsed = [LINE.match(line) for line in lines]
    assert all(parsed), lines
    totals = {int(m["total"]) for m in parsed if m}
    dones = [int(m["done"]) for m in parsed if m]
    assert dones == sorted(dones) and dones[0] == 0
    assert "done in" in lines[-1] and dones[-1] == max(totals) > 0
    assert "wrote" in out or "wrote" in err


def test_terminal_gets_a_bar_redrawn_in_place(inputs: Path) -> None:
    args, _ = CASES["animate"]
    out, err = _through_pty(args, inputs)
    assert "\r" in err and "[" + "#" * 24 + "]" in err
    last = err.replace("\r\n", "\n").split("\r")[-1]
    assert "5/5 frames (100 %)" in last and "done in" in last
    assert "\r" not in out and "wrote" in out
