"""`uavfleet validate` on the shipped scenarios and on the corpus of bad files.

Each file in tests/bad_scenarios/ holds one mistake; its `# expect:` comment is text
(starting with the field path) that must appear on stderr.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from uavfleet.cli import app, run

HERE = Path(__file__).parent
ROOT = HERE.parent
BAD = sorted((HERE / "bad_scenarios").glob("*.yaml"))
SHIPPED = sorted((ROOT / "scenarios").glob("paper_*.yaml"))


def expected(path: Path) -> list[str]:
    lines = path.read_text(encoding="utf-8").splitlines()
    return [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("# expect:")]


def test_corpus_is_big_enough_and_annotated() -> None:
    assert len(BAD) >= 20
    for f in BAD:
        assert expected(f), f"{f.name} has no '# expect:' line"


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_file_exits_2_naming_the_field(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = run(["validate", str(path)])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    for text in expected(path):
        assert text in err, f"{text!r} not in:\n{err}"
    assert "Traceback" not in err and "internal error" not in err


@pytest.mark.parametrize(
    "name", ["typo_margin", "uav_inside_obstacle", "yaml_syntax_error", "task_in_pocket"]
)
def test_bad_file_as_a_real_process(name: str) -> None:
    path = HERE / "bad_scenarios" / f"{name}.yaml"
    proc = subprocess.run(
        [sys.executable, "-c", "from uavfleet.cli import main; main()", "validate", str(path)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    for text in expected(path):
        assert text in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenarios_validate(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["validate", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert f"{path}: ok" in out


def test_summary_counts(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["validate", str(ROOT / "scenarios" / "paper_flight_popups.yaml")]) == 0
    out = capsys.readouterr().out
    assert "paper-flight-popups: 2 uavs, 4 tasks, 1 obstacles, 4 popups, 0 events" in out
    assert "area 800 m x 800 m" in out and "margin 10 m" in out


def test_shipped_scenarios_are_the_paper_ones() -> None:
    names = {p.name for p in SHIPPED}
    assert {"paper_simulation.yaml", "paper_flight_nofly.yaml", "paper_flight_popups.yaml"} <= names


def test_several_files_report_all_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    a = HERE / "bad_scenarios" / "speed_negative.yaml"
    b = HERE / "bad_scenarios" / "typo_margin.yaml"
    good = ROOT / "scenarios" / "paper_simulation.yaml"
    assert run(["validate", str(a), str(good), str(b)]) == 2
    out, err = capsys.readouterr()
    assert "uavs[1] (uav2).speed_mps" in err and "margn_m" in err
    assert f"{good}: ok" in out


def test_missing_file_and_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "file not found" in capsys.readouterr().err
    assert run(["validate", str(tmp_path)]) == 2
    assert "directory" in capsys.readouterr().err


def test_no_argument_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["validate"]) == 2
    assert "Usage" in capsys.readouterr().err


def _commands() -> list[str]:
    return sorted(app.commands)


@pytest.mark.parametrize("command", _commands())
def test_every_command_has_help(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Usage: ") and "--help" in out
