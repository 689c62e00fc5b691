"""Hostile input: every bad file gets exit status 2 and one message per problem naming the
field, never a traceback, an internal error (exit 1) or a hang.

Covers the reader's limits (size, nesting, alias expansion, keys, number syntax), the
physical and resource bounds of validation, seeds, far geodetic points, campaign specs,
and a mutation fuzz of the shipped scenarios.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavfleet.campaign import load_campaign
from uavfleet.cli import run
from uavfleet.errors import ScenarioError
from uavfleet.scenario import load_scenario, parse_scenario
from uavfleet.scenario import read as reader
from uavfleet.scenario.validate import MAX_TASKS, MAX_UAVS

HERE = Path(__file__).parent
ROOT = HERE.parent
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))
BASE_TEXT = """\
schema_version: 1
name: base
area_m: [0, 0, 100, 100]
margin_m: 2.0
obstacles:
  - id: hangar
    polygon: [[20, 20], [40, 20], [40, 40], [20, 40]]
popups:
  - id: threat1
    appears_s: 10
    polygon: [[70, 20], [80, 20], [75, 30]]
uavs:
  - {id: uav1, position: [5, 5], heading_deg: 45, speed_mps: 5.0, capabilities: [camera]}
  - {id: uav2, position: [95, 5], speed_mps: 4.0, kind: multirotor}
tasks:
  - {id: t1, position: [50, 50], type: camera}
  - {id: t2, position: [10, 90]}
events:
  - {at_s: 40, type: uav_lost, uav: uav2}
  - {at_s: 20, type: task_added, task: {id: t3, position: [90, 90]}}
"""


def base() -> dict[str, Any]:
    data = yaml.safe_load(BASE_TEXT)
    assert isinstance(data, dict)
    return data


def validate_text(tmp: Path, text: str, name: str = "s.yaml") -> tuple[int, str, str]:
    """``uavfleet validate`` on ``text``, in-process: (exit status, stdout, stderr)."""
    f = tmp / name
    f.write_text(text, encoding="utf-8")
    return validate_file(f)


def validate_file(f: Path | str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run(["validate", str(f)])
    return code, out.getvalue(), err.getvalue()


def assert_clean_refusal(code: int, err: str, *texts: str) -> None:
    """Exit 2; a header line, then one indented line per problem; each text present."""
    assert code == 2, err
    assert "Traceback" not in err and "internal error" not in err, err
    lines = err.rstrip("\n").split("\n")
    assert lines[0].endswith(("problem:", "problems:")), err
    n = int(lines[0].rsplit(" ", 2)[-2])
    assert len(lines) == n + 1 and all(ln.startswith("  ") and ln.strip() for ln in lines[1:])
    for t in texts:
        assert t in err, f"{t!r} not in:\n{err}"


def dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


# -- the reader: sizes, nesting, aliases ----------------------------------------------------


def alias_bomb(levels: int) -> str:
    """Each level a list of ten aliases of the previous one: 10**levels values expanded."""
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    return "description:\n  " + "\n  ".join(lines) + "\n"


@pytest.mark.parametrize("levels", [7, 9, 30])
def test_alias_bomb_is_refused_before_it_expands(tmp_path: Path, levels: int) -> None:
    code, _, err = validate_text(tmp_path, BASE_TEXT + alias_bomb(levels))
    assert_clean_refusal(code, err, "expands (through aliases) to more than 2000000 values")


def test_expansion_count_is_exact_below_the_limit() -> None:
    node = reader.compose("a: &a [1, 2, 3]\nb: [*a, *a, *a]\n")
    assert node is not None
    assert reader._check_expansion(node) is None  # 1 + 2 keys + (1+3) + (1 + 3*4) = 20
    old = reader.MAX_NODES
    try:
        reader.MAX_NODES = 19
        assert "more than 19 values" in str(reader._check_expansion(node))
        reader.MAX_NODES = 20
        assert reader._check_expansion(node) is None
    finally:
        reader.MAX_NODES = old


def test_recursive_alias_is_refused(tmp_path: Path) -> None:
    code, _, err = validate_text(tmp_path, BASE_TEXT + "description: &d [1, *d]\n")
    assert_clean_refusal(code, err, "recursive alias")


def test_ordinary_aliases_and_merge_keys_still_work(tmp_path: Path) -> None:
    plain = load_scenario(_write(tmp_path, BASE_TEXT, "plain.yaml"))
    text = BASE_TEXT.replace("capabilities: [camera]}", "capabilities: &caps [camera]}")
    text = text.replace("kind: multirotor}", "kind: multirotor, capabilities: *caps}")
    s = load_scenario(_write(tmp_path, text))
    assert s.uavs[1].capabilities == frozenset({"camera"})
    # a merge key whose own key overrides a merged one is no duplicate
    text = BASE_TEXT.replace(
        "  - {id: uav2, position: [95, 5], speed_mps: 4.0, kind: multirotor}",
        "  - {<<: {speed_mps: 9.0, kind: multirotor}, id: uav2, position: [95, 5], speed_mps: 4.0}",
    )
    assert load_scenario(_write(tmp_path, text)) == plain


def _write(tmp: Path, text: str, name: str = "s.yaml") -> Path:
    f = tmp / name
    f.write_text(text, encoding="utf-8")
    return f


@pytest.mark.parametrize("loader", ["libyaml", "python"])
@pytest.mark.parametrize("text", ["[" * 5000, "[" * 100 + "]" * 100, "a:\n" + "- " * 200 + "1"])
def test_deep_yaml_nesting_is_refused(loader: str, text: str) -> None:
    cls = reader._CLoader if loader == "libyaml" else reader._PyLoader
    if loader == "libyaml" and not yaml.__with_libyaml__:
        pytest.skip("PyYAML without libyaml")
    with pytest.raises((yaml.YAMLError, reader.Refused), match="nest"):
        reader.load_yaml("description: " + text if text.startswith("[") else text, cls)


def test_deep_nesting_through_validate(tmp_path: Path) -> None:
    code, _, err = validate_text(tmp_path, BASE_TEXT + "description: " + "[" * 5000 + "\n")
    assert_clean_refusal(code, err, "nest")
    code, _, err = validate_text(tmp_path, BASE_TEXT + "description: " + "[" * 70 + "]" * 70)
    assert_clean_refusal(code, err, "nest")


@pytest.mark.parametrize("depth", [70, 5000, 100_000])
def test_deep_json_nesting_is_refused(tmp_path: Path, depth: int) -> None:
    text = json.dumps(base())[:-1] + ', "description": ' + "[" * depth + "]" * depth + "}"
    code, _, err = validate_text(tmp_path, text, "s.json")
    assert_clean_refusal(code, err, "JSON: nested deeper than 64 levels")


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    with big.open("w") as f:
        f.write(BASE_TEXT)
        f.write("#" * reader.MAX_FILE_BYTES)
    code, _, err = validate_file(big)
    assert_clean_refusal(code, err, "too big: more than 4 MiB")


def test_an_endless_file_is_refused() -> None:
    if not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    code, _, err = validate_file("/dev/zero")
    assert_clean_refusal(code, err, "too big")


@pytest.mark.parametrize(
    ("section", "n", "text"),
    [
        ("uavs", MAX_UAVS + 1, f"uavs: too many: {MAX_UAVS + 1} UAVs, at most {MAX_UAVS}"),
        ("tasks", MAX_TASKS + 1, f"tasks: too many: {MAX_TASKS + 1} tasks"),
    ],
)
def test_huge_lists_are_refused_before_any_geometry(
    tmp_path: Path, section: str, n: int, text: str
) -> None:
    d = base()
    d[section] = [
        {"id": f"x{i}", "position": [1.0 + i % 90, 1.0], "speed_mps": 1.0}
        if section == "uavs"
        else {"id": f"x{i}", "position": [1.0 + i % 90, 1.0]}
        for i in range(n)
    ]
    d["events"] = []
    code, _, err = validate_text(tmp_path, json.dumps(d), "s.json")
    assert_clean_refusal(code, err, text)


def test_a_polygon_with_too_many_vertices_is_refused() -> None:
    d = base()
    n = 10_001
    d["obstacles"][0]["polygon"] = [
        [50 + 10 * math.cos(2 * math.pi * k / n), 50 + 10 * math.sin(2 * math.pi * k / n)]
        for k in range(n)
    ]
    with pytest.raises(
        ScenarioError, match=r"obstacles\[0\] \(hangar\)\.polygon: too many vertices"
    ):
        parse_scenario(d)


# -- keys and scalars -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "text"),
    [
        ("1: 2", "key '1' is not a string (YAML reads it as a number; quote it)"),
        ("yes: 2", "key 'yes' is not a string (YAML reads it as true or false; quote it)"),
        ("null: 2", "key 'null' is not a string"),
        ("? [a, b]\n: 1", "not a string"),
    ],
)
def test_non_string_keys_are_refused_with_their_line(tmp_path: Path, line: str, text: str) -> None:
    code, _, err = validate_text(tmp_path, BASE_TEXT + line + "\n")
    assert_clean_refusal(code, err, text, "line 21")


@pytest.mark.parametrize(
    "text",
    ["1e-1", "2E+5", "-3e2", ".5e1", "1_000e-3", "7e0", "1.5e3", "+2e-2"],
)
def test_scientific_notation_is_a_number(text: str) -> None:
    assert reader.load_yaml(f"v: {text}\n") == {"v": float(text.replace("_", ""))}


def test_scientific_margin_in_a_file(tmp_path: Path) -> None:
    s = load_scenario(_write(tmp_path, BASE_TEXT.replace("margin_m: 2.0", "margin_m: 1e-1")))
    assert s.margin_m == 0.1


def test_quoted_scientific_notation_is_text(tmp_path: Path) -> None:
    code, _, err = validate_text(tmp_path, BASE_TEXT.replace("margin_m: 2.0", "margin_m: '1e-1'"))
    assert_clean_refusal(code, err, "margin_m: expected a number, got '1e-1'")


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e5, max_value=1e5))
@settings(max_examples=200, deadline=None)
def test_every_float_written_as_e_notation_reads_back(x: float) -> None:
    for text in (f"{x:e}", f"{x:E}", f"{x:.0e}", repr(x)):
        got = reader.load_yaml(f"v: {text}\n")["v"]
        assert isinstance(got, float | int) and got == float(text)


@pytest.mark.parametrize(
    ("edit", "text"),
    [
        (("margin_m: 2.0", "margin_m: yes"), "margin_m: expected a number, got True"),
        (
            ("speed_mps: 4.0", "speed_mps: on"),
            "uavs[1] (uav2).speed_mps: expected a number, got True",
        ),
        (("speed_mps: 4.0", "speed_mps: 1" + "0" * 5000), "cannot read a value"),
        (("speed_mps: 4.0", "speed_mps: .nan"), "must be a finite number"),
        (("speed_mps: 4.0", "speed_mps: -.inf"), "must be a finite number"),
        (("speed_mps: 4.0", "speed_mps: 1e999"), "must be a finite number"),
        (("id: t2", "id: 2024-13-45"), None),  # a date-like id is text, even an impossible one
        (("id: t2", "id: 2024-01-01"), None),
        (("id: t2", 'id: "a\\nb"'), "tasks[1].id: must not contain control characters"),
        (("id: t2", "id: " + "x" * 200), "tasks[1].id: too long: 200 characters, at most 128"),
        (("name: base", "name: " + "é" * 129), "name: too long"),
        (("id: t2", "id: !!binary aGVsbG8="), "tasks[1].id: expected a string"),
        (("id: t2", "id: !!python/object:os.system x"), "could not determine a constructor"),
    ],
)
def test_odd_scalars(tmp_path: Path, edit: tuple[str, str], text: str | None) -> None:
    code, _, err = validate_text(tmp_path, BASE_TEXT.replace(*edit))
    if text is None:
        assert code == 0, err
    else:
        assert_clean_refusal(code, err, text)


def test_huge_ints_in_json(tmp_path: Path) -> None:
    raw = json.dumps(base()).replace('"speed_mps": 4.0', '"speed_mps": 1' + "0" * 5000)
    code, _, err = validate_text(tmp_path, raw, "s.json")
    assert_clean_refusal(code, err, "JSON:")


# -- physical and resource bounds -------------------------------------------------------------

EXTREME: list[tuple[str, Callable[[dict[str, Any]], None], str]] = [
    ("coord 1e200", lambda d: d["tasks"][0].update(position=[1e200, 50]), "tasks[0] (t1).position"),
    ("uav coord", lambda d: d["uavs"][0].update(position=[5, -1e10]), "uavs[0] (uav1).position"),
    (
        "polygon 1e200",
        lambda d: d["obstacles"][0].update(polygon=[[0, 0], [1e200, 0], [0, 1e200]]),
        "obstacles[0] (hangar).polygon[1]: (1e+200, 0) is outside ±1e+07 m",
    ),
    ("area 1e300", lambda d: d.update(area_m=[0, 0, 1e300, 100]), "area_m: must lie within"),
    ("margin 1e308", lambda d: d.update(margin_m=1e308), "margin_m: must be <= 100000 m"),
    ("dt 1e-6", lambda d: d.update(sim={"dt_s": 1e-6}), "sim.dt_s: 1e-06 s gives 900000001 ticks"),
    ("t_max 1e300", lambda d: d.update(sim={"t_max_s": 1e300}), "sim.t_max_s: must be <= 1e+07 s"),
    (
        "uav-ticks",
        lambda d: (
            d["uavs"].append({"id": "u3", "position": [50, 5], "speed_mps": 1}),
            d.update(sim={"dt_s": 0.001, "t_max_s": 9000}),
        ),
        "sim.dt_s: 9000001 ticks x 3 UAVs = 27000003 UAV-ticks (0.8 GiB of trace)",
    ),
    (
        "candidates 1e12",
        lambda d: d.update(avoidance={"candidates": 10**12}),
        "avoidance.candidates: must be in [1, 1001]",
    ),
    (
        "speed 1e300",
        lambda d: d["uavs"][0].update(speed_mps=1e300),
        "uavs[0] (uav1).speed_mps: must be <=",
    ),
    (
        "heading 1e300",
        lambda d: d["uavs"][0].update(heading_deg=1e300),
        "uavs[0] (uav1).heading_deg",
    ),
    ("turn 1e300", lambda d: d["uavs"][0].update(max_turn_rate_dps=1e300), "max_turn_rate_dps"),
    ("accel 1e300", lambda d: d["uavs"][0].update(max_accel_mps2=1e300), "max_accel_mps2"),
    (
        "popup speed",
        lambda d: d["popups"][0].update(velocity_mps=[1e300, 1e300]),
        "popups[0] (threat1).velocity_mps: speed 1.41421e+300 m/s",
    ),
    (
        "appears 1e300",
        lambda d: d["popups"][0].update(appears_s=1e300),
        "popups[0] (threat1).appears_s",
    ),
    ("at_s 1e300", lambda d: d["events"][0].update(at_s=1e300), "events[0].at_s"),
    ("w_d 1e308", lambda d: d.update(assignment={"w_d": 1e308}), "assignment.w_d"),
    ("budget", lambda d: d.update(planning={"budget_s": 1e300}), "planning.budget_s"),
    ("horizon", lambda d: d.update(avoidance={"horizon_s": 1e300}), "avoidance.horizon_s"),
    ("influence", lambda d: d.update(avoidance={"influence_m": 1e300}), "avoidance.influence_m"),
    ("sensor", lambda d: d.update(sim={"sensor_range_m": 1e300}), "sim.sensor_range_m"),
    ("radius", lambda d: d.update(sim={"task_radius_m": 1e300}), "sim.task_radius_m"),
    ("stall", lambda d: d.update(sim={"stall_timeout_s": 1e300}), "sim.stall_timeout_s"),
    ("seed -1", lambda d: d.update(sim={"seed": -1}), "sim.seed: must be in [0, 2**63 - 1]"),
    ("seed 2**64", lambda d: d.update(sim={"seed": 2**64}), "sim.seed: must be in [0, 2**63 - 1]"),
    (
        "alt",
        lambda d: d.update(origin={"lat_deg": 0, "lon_deg": 0, "alt_m": 1e300}),
        "origin.alt_m",
    ),
]


@pytest.mark.parametrize(("mutate", "text"), [e[1:] for e in EXTREME], ids=[e[0] for e in EXTREME])
def test_extreme_numbers_are_refused_naming_the_field(
    tmp_path: Path, mutate: Callable[[dict[str, Any]], None], text: str
) -> None:
    d = base()
    mutate(d)
    code, _, err = validate_text(tmp_path, json.dumps(d), "s.json")
    assert_clean_refusal(code, err, text)


@pytest.mark.parametrize("margin", [0.0, 5e-324, 1e-300])
@pytest.mark.parametrize(
    "polygon",
    [
        [[5e-324, 0], [1e-323, 0], [1e-323, 1e-323]],
        [[0, 0], [1e-320, 0], [0, 1e-320]],
        [[1e-300, 1e-300], [2e-300, 1e-300], [1e-300, 2e-300]],
        [[1e7, 1e7], [1e7 - 1e-9, 1e7], [1e7, 1e7 - 1e-9]],
    ],
)
def test_tiny_polygons_never_crash(tmp_path: Path, margin: float, polygon: list[Any]) -> None:
    d = base()
    d["margin_m"] = margin
    d["obstacles"][0]["polygon"] = polygon
    d.pop("area_m")
    code, _, err = validate_text(tmp_path, json.dumps(d), "s.json")
    assert code in (0, 2), err
    if code == 2:
        assert_clean_refusal(code, err, "obstacles[0] (hangar).polygon")


# -- seeds ------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", ["-1", str(2**63), str(2**64), "1e3", "nan"])
@pytest.mark.parametrize("command", ["run", "generate"])
def test_bad_seeds_are_usage_errors(command: str, seed: str, tmp_path: Path) -> None:
    args = (
        ["run", str(ROOT / "scenarios" / "paper_simulation.yaml"), "--out", str(tmp_path / "o")]
        if command == "run"
        else ["generate", "--out", str(tmp_path / "g.yaml")]
    )
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = run([*args, "--seed", seed])
    assert code == 2, err.getvalue()
    assert "--seed" in err.getvalue() and "Traceback" not in err.getvalue()
    assert not (tmp_path / "o").exists() and not (tmp_path / "g.yaml").exists()


def test_largest_seed_is_accepted(tmp_path: Path) -> None:
    out = tmp_path / "g.yaml"
    with contextlib.redirect_stderr(io.StringIO()):
        args = ["--uavs", "1", "--tasks", "1", "--obstacles", "0", "--out", str(out)]
        code = run(["generate", *args, "--seed", str(2**63 - 1)])
    assert code == 0
    assert load_scenario(out).uavs


# -- geodetic points far from the origin --------------------------------------------------------


def geo(points: list[list[float]]) -> dict[str, Any]:
    return {
        "schema_version": 1,
        "name": "geo",
        "coordinates": "geodetic",
        "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "uavs": [{"id": "u1", "position": [47.0, 8.0], "speed_mps": 5}],
        "tasks": [{"id": f"t{i}", "position": p} for i, p in enumerate(points)],
    }


@pytest.mark.parametrize(
    "point",
    [[-47.0, 188.0], [-47.0, -172.0], [47.0, 188.0], [-90.0, 0.0], [30.0, 8.0], [47.0, 30.0]],
    ids=["antipode", "antipode-west", "far-east", "south-pole", "3000km-south", "1700km-east"],
)
def test_far_geodetic_points_are_refused(point: list[float]) -> None:
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(geo([point]))
    (p,) = ei.value.problems
    assert p.path == "tasks[0].position"
    assert "km from the origin; geodetic points must lie within 1000 km of it" in p.message


@pytest.mark.parametrize("point", [[47.0, 8.0], [47.5, 8.5], [52.0, 8.0], [47.0, 20.0]])
def test_near_geodetic_points_are_kept(point: list[float]) -> None:
    s = parse_scenario(geo([point]))
    assert math.hypot(*s.tasks[0].position) < 1e6


def test_range_check_matches_a_great_circle_oracle() -> None:
    from uavfleet.io.geo import GeoOrigin

    o = GeoOrigin(47.0, 8.0)
    lats = [47.0, 47.0, 30.0, -47.0, 0.0]
    lons = [8.0, 9.0, 8.0, 188.0, 98.0]
    r = o.range_m(lats, lons)
    for lat, lon, got in zip(lats, lons, r.tolist(), strict=True):
        p1, p2 = math.radians(47.0), math.radians(lat)
        dl = math.radians(lon - 8.0)
        c = math.sin(p1) * math.sin(p2) + math.cos(p1) * math.cos(p2) * math.cos(dl)
        theta = math.acos(max(-1.0, min(1.0, c)))
        chord = 2 * 6_371_000 * math.sin(theta / 2)  # the straight line on a sphere
        assert got == pytest.approx(chord, rel=0.01, abs=1.0)


# -- campaign specs ---------------------------------------------------------------------------

BAD_CAMPAIGNS: list[tuple[dict[str, Any], str]] = [
    ({"runs": [{"generate": {"kind": "boat"}}]}, "runs[0].generate.kind"),
    ({"runs": [{"generate": {"seed": -1}}]}, "runs[0].generate.seed"),
    ({"runs": [{"generate": {"seed": 2**64}}]}, "runs[0].generate.seed"),
    ({"runs": [{"generate": {"uavs": True}}]}, "runs[0].generate.uavs"),
    ({"runs": [{"generate": {"uavs": 10**6}}]}, "runs[0].generate.uavs"),
    ({"runs": [{"generate": {"margin": float("nan")}}]}, "runs[0].generate.margin"),
    ({"runs": [{"generate": {"speed_mps": 1e300}}]}, "runs[0].generate.speed_mps"),
    ({"runs": [{"generate": {"area": [0, 0, 1e300, 1]}}]}, "runs[0].generate: Value error"),
    ({"runs": [{"scenario": "x.yaml", "seeds": [-1]}]}, "runs[0].seeds[0]"),
    ({"runs": [{"scenario": "x.yaml", "seeds": [1.5]}]}, "runs[0].seeds[0]"),
]


@pytest.mark.parametrize(("doc", "text"), BAD_CAMPAIGNS, ids=[t for _, t in BAD_CAMPAIGNS])
def test_bad_campaign_specs_are_refused_up_front(
    tmp_path: Path, doc: dict[str, Any], text: str
) -> None:
    spec = tmp_path / "c.json"
    spec.write_text(json.dumps(doc), encoding="utf-8")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = run(["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert code == 2, err.getvalue()
    assert text.replace(": Value error", "") in err.getvalue()
    assert "Traceback" not in err.getvalue()
    assert not (tmp_path / "out").exists()
    with pytest.raises(ScenarioError):
        load_campaign(spec)


def test_campaign_kinds_are_the_vehicle_kinds() -> None:
    import typing

    from uavfleet.campaign import _Kind
    from uavfleet.world import VehicleKind

    assert set(typing.get_args(_Kind)) == {k.value for k in VehicleKind}


# -- mutation fuzz of the shipped scenarios -------------------------------------------------------

ODD_VALUES: list[Any] = [
    0,
    -1,
    -0.0,
    1e-323,
    5e-324,
    1e-300,
    1e7,
    1e7 + 1,
    1e200,
    -1e308,
    1e308,
    float("nan"),
    float("inf"),
    -float("inf"),
    2**63,
    -(2**63) - 1,
    10**30,
    True,
    False,
    None,
    "",
    "x",
    "1e-1",
    "fast",
    "é" * 200,
    "a\nb",
    "\u2028",
    "\x00",
    "uav1",
    "t1",
    [],
    [0],
    [1, 2, 3],
    [[0, 0], [1, 0]],
    [[0, 0], [1, 0], [0, 1]],
    [1e300, 1e300],
    {},
    {"id": "z"},
    {"x": 1},
]


def paths_of(x: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    yield prefix
    if isinstance(x, dict):
        for k, v in x.items():
            yield from paths_of(v, (*prefix, k))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from paths_of(v, (*prefix, i))


def _parent(d: Any, path: tuple[Any, ...]) -> Any:
    for p in path[:-1]:
        d = d[p]
    return d


# keys a file may give but the shipped ones mostly leave at their defaults
KNOWN = [
    ("margin_m",),
    ("sim", "dt_s"),
    ("sim", "t_max_s"),
    ("sim", "seed"),
    ("sim", "sensor_range_m"),
    ("sim", "task_radius_m"),
    ("avoidance", "candidates"),
    ("avoidance", "horizon_s"),
    ("avoidance", "influence_m"),
    ("assignment", "w_d"),
    ("assignment", "budget_s"),
    ("planning", "budget_s"),
    ("origin", "lat_deg"),
]


def mutate(d: Any, path: tuple[Any, ...], how: str, value: Any) -> None:
    if how == "set_known":
        node = d
        for p in path[:-1]:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[path[-1]] = copy.deepcopy(value)
        return
    parent = _parent(d, path)
    key = path[-1]
    if how == "replace":
        parent[key] = copy.deepcopy(value)
    elif how == "delete":
        del parent[key]
    elif how == "duplicate" and isinstance(parent, list):
        parent.insert(key, copy.deepcopy(parent[key]))
    elif how == "add_key" and isinstance(parent[key], dict):
        parent[key]["zz_unknown"] = copy.deepcopy(value)
    elif (
        how == "scale"
        and isinstance(parent[key], int | float)
        and not isinstance(parent[key], bool)
    ):
        parent[key] = parent[key] * 1e12


_TRIED: Counter[str] = Counter()


@st.composite
def mutations(draw: st.DrawFn) -> tuple[str, Any, list[str]]:
    f = draw(st.sampled_from(SHIPPED))
    data = yaml.safe_load(f.read_text(encoding="utf-8"))
    done: list[str] = []
    for _ in range(draw(st.integers(1, 3))):
        how = draw(
            st.sampled_from(
                [
                    "replace",
                    "replace",
                    "replace",
                    "delete",
                    "duplicate",
                    "add_key",
                    "scale",
                    "set_known",
                    "set_known",
                ]
            )
        )
        paths = KNOWN if how == "set_known" else [p for p in paths_of(data) if p]
        path = draw(st.sampled_from(paths))
        value = draw(
            st.sampled_from(ODD_VALUES) | st.floats() | st.integers() | st.text(max_size=5)
        )
        mutate(data, path, how, value)
        done.append(f"{how} {'.'.join(map(str, path))}")
    return f.name, data, done


@settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(mutations(), st.sampled_from(["yaml", "json"]))
def test_mutated_shipped_scenarios_validate_or_exit_2(
    tmp_path: Path, case: tuple[str, Any, list[str]], fmt: str
) -> None:
    name, data, done = case
    text = json.dumps(data, allow_nan=True) if fmt == "json" else dump(data)
    code, out, err = validate_text(tmp_path, text, f"m.{fmt}")
    _TRIED[f"exit {code}"] += 1
    assert code in (0, 2), f"{name} {done}: exit {code}\n{err}"
    if code == 2:
        assert_clean_refusal(code, err)
        assert out == ""
    else:
        assert err == "" and ": ok" in out
        assert_affordable(load_scenario(tmp_path / f"m.{fmt}"))


def assert_affordable(s: Any) -> None:
    """What validates can be run: a trace of at most 0.6 GiB, a planner that builds and
    plans from each UAV to the first task, finite costs."""
    from uavfleet.planning import IntersectionPlanner

    ticks = math.floor(s.sim.t_max_s / s.sim.dt_s) + 1
    assert ticks * len(s.uavs) * 33 <= 0.65 * 2**30
    assert 1 <= s.avoidance.candidates <= 1001
    assert s.uavs[0].speed_mps * s.sim.t_max_s < 1e12
    planner = IntersectionPlanner([o.shape() for o in s.obstacles], margin_m=s.margin_m)
    if s.tasks:
        for u in s.uavs:
            r = planner.plan(u.position, s.tasks[0].position)
            assert math.isfinite(r.length) or not r.ok


def test_shipped_scenarios_are_all_fuzzed() -> None:
    assert len(SHIPPED) >= 4 and all(p.suffix == ".yaml" for p in SHIPPED)


# -- messages name list elements by id as well as by index -----------------------------------


def test_messages_name_elements_by_id_and_index(tmp_path: Path) -> None:
    d = base()
    d["tasks"][0]["position"] = [1e200, 0]
    d["uavs"][1]["speed_mps"] = -1
    d["obstacles"][0]["polygon"][1] = [float("nan"), 0]
    d["events"][1]["task"]["position"] = [1e9, 1e9]
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(d)
    shown = {str(p).split(":")[0] for p in ei.value.problems}
    assert shown == {"obstacles[0] (hangar).polygon[1][0]"}  # types first
    d["obstacles"][0]["polygon"][1] = [40, 20]
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(d)
    got = {p.path: str(p).split(":")[0] for p in ei.value.problems}
    assert got == {
        "tasks[0].position": "tasks[0] (t1).position",
        "uavs[1].speed_mps": "uavs[1] (uav2).speed_mps",
        "events[1].task.position": "events[1].task.position",
    }
    code, _, err = validate_text(tmp_path, dump(d))
    assert_clean_refusal(code, err, "tasks[0] (t1).position: (1e+200, 0) is outside", "(line ")


@given(st.text(min_size=1, max_size=60))
@settings(max_examples=100, deadline=None)
def test_any_id_is_shown_on_one_line(ident: str) -> None:
    d = base()
    d["tasks"][0]["id"] = ident
    d["tasks"][0]["position"] = [1e200, 0]
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(d)
    for p in ei.value.problems:
        assert "\n" not in str(p) and "\r" not in str(p)
        assert str(p).startswith(p.path.split(".")[0].split("[")[0])
