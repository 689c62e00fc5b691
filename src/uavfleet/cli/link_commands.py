"""Commands at the real-aircraft edge: ``import-zones`` and ``sim-vehicle``.

They only parse arguments, call :mod:`uavfleet.io` / :mod:`uavfleet.link`, write files
and print; errors are :class:`~uavfleet.errors.UAVFleetError` (exit status 2).
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from uavfleet.cli.app import app


@app.command("import-zones")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--origin",
    metavar="LAT,LON[,ALT]",
    help="Origin of the local frame (deg, deg, m). Default: the scenario's origin with "
    "--scenario, else the centroid of the zones.",
)
@click.option(
    "--scenario",
    "scenario_file",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Add the zones to this scenario's obstacles and write the complete scenario, in "
    "its own coordinates (metres, or [lat, lon] for a geodetic file), checked as a whole.",
)
@click.option(
    "--max-km",
    type=click.FloatRange(0.001, 20000.0),
    default=500.0,
    show_default=True,
    help="Refuse zones farther than this from the origin (swapped coordinates, wrong origin).",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the YAML here (all or nothing) instead of standard output.",
)
def import_zones(
    file: Path, origin: str | None, scenario_file: Path | None, max_km: float, out: Path | None
) -> None:
    """Turn no-fly zones from FILE (.geojson or .kml, positions [lon, lat]) into obstacles.

    Without --scenario it prints a fragment (`origin:` and `obstacles:` in local east-north
    metres) to paste into a scenario; with --scenario it writes that scenario with the zones
    added, ready to run. Altitude limits (GeoJSON properties floor_m/ceiling_m and the like,
    KML ExtendedData or altitudes drawn relativeToGround) are kept as each obstacle's
    floor_m/ceiling_m; the planner is 2-D and avoids a zone at every altitude.

    \b
    Examples:
      uavfleet import-zones zones.geojson --origin 47.3977,8.5456 > zones.yaml
      uavfleet import-zones zones.kml --scenario mission.yaml --out mission_zones.yaml
    """
    from uavfleet.io.geo import GeoOrigin
    from uavfleet.io.zones import (
        check_near_origin,
        default_origin,
        merge_into_scenario,
        obstacles_yaml,
        read_zones,
        zones_to_obstacles,
    )

    geo_origin = GeoOrigin.parse(origin) if origin else None
    zones = read_zones(file)
    if scenario_file is not None:
        text, geo_origin = merge_into_scenario(zones, scenario_file, geo_origin, max_km)
        how = f"from {scenario_file.name}" if origin is None else "given"
    else:
        how = "given"
        if geo_origin is None:
            geo_origin = default_origin(zones)
            how = "centroid of the zones"
        check_near_origin(zones, geo_origin, max_km, file.name)
        text = obstacles_yaml(zones_to_obstacles(zones, geo_origin), geo_origin, file.name)
    note = (
        f"origin: lat {geo_origin.lat_deg:.7f} deg, lon {geo_origin.lon_deg:.7f} deg, "
        f"alt {geo_origin.alt_m:g} m ({how}); {len(zones)} zone{'s' if len(zones) != 1 else ''}"
    )
    if out is None:
        click.echo(text, nl=False)
        click.echo(note, err=True)
    else:
        from uavfleet.io.files import atomic_write_text

        atomic_write_text(out, text)
        click.echo(f"{note}; wrote {out}")


@app.command("sim-vehicle")
@click.option("--id", "uav_id", default="uav1", show_default=True, help="Vehicle name.")
@click.option(
    "--port",
    type=click.IntRange(1, 65535),
    default=14551,
    show_default=True,
    help="UDP port of the ground station on --host (the vehicle sends there first).",
)
@click.option("--host", default="127.0.0.1", show_default=True)
@click.option("--url", help="A pymavlink address instead of udpout:HOST:PORT.")
@click.option(
    "--scenario",
    "scenario_file",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Start as the scenario's UAV --id (position, heading, speed, turn rate; the "
    "scenario needs an origin). --lat/--lon and the others given still override.",
)
@click.option("--lat", type=float, help="Start latitude (deg).")
@click.option("--lon", type=float, help="Start longitude (deg).")
@click.option(
    "--alt", "alt_m", type=float, default=100.0, show_default=True, help="Height above home (m)."
)
@click.option(
    "--heading",
    "heading_deg",
    type=float,
    help="Start heading, compass degrees: clockwise from north, as MAVLink sends it (a "
    "scenario's heading_deg is counter-clockwise from east; --scenario converts it).  "
    "[default: 0, north]",
)
@click.option(
    "--speed",
    "speed_mps",
    type=click.FloatRange(min=0.1),
    help="m/s.  [default: 15; with --dynamics jsbsim, the middle of the aircraft's range]",
)
@click.option(
    "--turn-rate-dps",
    type=click.FloatRange(min=0.1),
    help="[default: 30; with --dynamics jsbsim, the aircraft's (not settable)]",
)
@click.option(
    "--dynamics",
    type=click.Choice(["kinematic", "jsbsim"]),
    help="Fly uavfleet's kinematic model, or a JSBSim aircraft (--aircraft) under uavfleet's "
    "autopilot loops (the jsbsim extra).  [default: kinematic, or the --scenario UAV's]",
)
@click.option(
    "--aircraft",
    help="The JSBSim aircraft for --dynamics jsbsim: c172x, c172p or J3Cub.  "
    "[default: c172x, or the --scenario UAV's]",
)
@click.option(
    "--rate",
    type=click.FloatRange(min=0.01, max=1000.0),
    default=1.0,
    show_default=True,
    help="Simulated time runs RATE times wall time (tests, demos); the ground station's "
    "--rate must match.",
)
@click.option(
    "--system-id",
    type=click.IntRange(1, 254),
    help="MAVLink system id.  [default: the --id's trailing number (uav3 -> 3), else its "
    "place in --scenario, else 1]",
)
@click.option(
    "--key",
    "key_file",
    type=click.Path(dir_okay=False, path_type=Path),
    help="MAVLink 2 signing key file (32 bytes raw or 64 hex digits, mode 0600).",
)
@click.option(
    "--signing-state",
    type=click.Path(dir_okay=False, path_type=Path),
    help="File for the signing timestamps (kept across restarts).  [default: KEY.ID.state.json]",
)
@click.option(
    "--duration", type=float, help="Stop after this many seconds (default: run until killed)."
)
@click.option(
    "--wind",
    metavar="SPEED@FROM",
    help="Steady wind: SPEED in m/s @ the compass direction it blows FROM, in degrees "
    "clockwise from north (5@270: 5 m/s from the west, drifting the aircraft east). "
    "SPEED must be below the airspeed.  [default: no wind]",
)
def sim_vehicle(
    uav_id: str,
    port: int,
    host: str,
    url: str | None,
    scenario_file: Path | None,
    lat: float | None,
    lon: float | None,
    alt_m: float,
    heading_deg: float | None,
    speed_mps: float | None,
    turn_rate_dps: float | None,
    dynamics: str | None,
    aircraft: str | None,
    rate: float,
    system_id: int | None,
    key_file: Path | None,
    signing_state: Path | None,
    duration: float | None,
    wind: str | None,
) -> None:
    """Run a simulated fixed-wing aircraft that speaks MAVLink 2 over UDP.

    It loiters at its start point until commanded; a ground station listening on
    udpin:HOST:PORT can read its position and send guided go-to, loiter and missions.
    It obeys only commands addressed to its system id (--system-id) and, with --key,
    signed ones: signing timestamps are kept in KEY.ID.state.json next to the key file
    (or --signing-state), so packets it accepted before a restart are refused after.
    """
    import math
    import signal
    import threading

    from uavfleet.errors import InputError
    from uavfleet.link.ground_station import ScaledClock
    from uavfleet.link.signing import load_key
    from uavfleet.link.sim_vehicle import SimVehicle, SimVehicleConfig, compass_deg

    if scenario_file is not None:
        from uavfleet.io.geo import GeoOrigin
        from uavfleet.scenario import load_scenario

        sc = load_scenario(scenario_file)
        if sc.origin is None:
            raise InputError(f"--scenario: {scenario_file.name} has no origin: (lat/lon unknown)")
        spec = next((u for u in sc.uavs if u.id == uav_id), None)
        if spec is None:
            ids = ", ".join(u.id for u in sc.uavs)
            raise InputError(f"--id: no UAV {uav_id!r} in {scenario_file.name} (it has {ids})")
        o = GeoOrigin.of(sc.origin)
        s_lat, s_lon = o.point_to_geodetic(*spec.position)
        lat = s_lat if lat is None else lat
        lon = s_lon if lon is None else lon
        if heading_deg is None:
            heading_deg = compass_deg(spec.heading_rad)
        if speed_mps is None:
            speed_mps = spec.speed_mps
        if dynamics is None:
            dynamics = spec.dynamics.value
        if aircraft is None and spec.aircraft is not None:
            aircraft = spec.aircraft
        if turn_rate_dps is None and dynamics != "jsbsim":
            turn_rate_dps = math.degrees(spec.max_turn_rate_rad_s)
        if system_id is None:
            from uavfleet.link.ground_station import resolve_system_ids

            system_id = resolve_system_ids([u.id for u in sc.uavs], {})[uav_id]
    if lat is None or lon is None:
        raise InputError("--lat and --lon (or --scenario with --id) are required")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise InputError(f"--lat/--lon: ({lat}, {lon}) is not a point on Earth")
    if dynamics == "jsbsim":
        speed_mps, aircraft = _jsbsim_options(aircraft, speed_mps, turn_rate_dps)
    elif aircraft is not None:
        raise InputError("--aircraft: only with --dynamics jsbsim")
    if dynamics == "jsbsim" and wind is not None:
        raise InputError("--wind: the JSBSim vehicle flies in still air; leave --wind out")
    key = load_key(key_file) if key_file is not None else None
    address = url or f"udpout:{host}:{port}"
    if system_id is None:
        from uavfleet.link._mav import system_id_for

        system_id = system_id_for(uav_id)
    config = SimVehicleConfig(
        id=uav_id,
        lat_deg=lat,
        lon_deg=lon,
        alt_m=alt_m,
        heading_deg=0.0 if heading_deg is None else heading_deg,
        speed_mps=15.0 if speed_mps is None else speed_mps,
        turn_rate_dps=30.0 if turn_rate_dps is None else turn_rate_dps,
        system_id=system_id,
        dynamics=dynamics or "kinematic",
        aircraft=aircraft or "c172x",
        wind_mps=parse_wind(wind, 15.0 if speed_mps is None else speed_mps),
    )
    stop = threading.Event()

    def _stop(_sig: int, _frame: object) -> None:
        stop.set()

    old = signal.signal(signal.SIGTERM, _stop)
    if key_file is not None and signing_state is None:
        signing_state = key_file.with_name(f"{key_file.name}.{uav_id}.state.json")
    vehicle = SimVehicle(
        config,
        address,
        key=key,
        clock=ScaledClock(rate),
        signing_state=signing_state if key is not None else None,
    )
    what = f"JSBSim {aircraft}" if dynamics == "jsbsim" else "simulated fixed-wing"
    click.echo(
        f"{uav_id}: {what} at {lat:.7f}, {lon:.7f}, MAVLink 2 system {system_id} "
        f"on {address}{' (signed)' if key else ''}{f', {rate:g}x time' if rate != 1 else ''}; "
        "Ctrl-C to stop",
        err=True,
    )
    timer = threading.Timer(duration, stop.set) if duration is not None else None
    if timer is not None:
        timer.daemon = True
        timer.start()
    try:
        vehicle.serve(stop)
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        if timer is not None:
            timer.cancel()
        vehicle.close()
        signal.signal(signal.SIGTERM, old)
    rejected = vehicle.signing.rejected if vehicle.signing else 0
    click.echo(
        f"{uav_id}: stopped after {vehicle._clock() - vehicle._t0:.1f} s; "
        f"{len(vehicle.stats.commands_accepted)} commands accepted, {rejected} messages rejected",
        err=True,
    )


def _jsbsim_options(
    aircraft: str | None, speed_mps: float | None, turn_rate_dps: float | None
) -> tuple[float, str]:
    """``--aircraft`` and ``--speed`` for ``--dynamics jsbsim``, checked as a scenario's
    (:mod:`uavfleet.vehicles.aircraft`); the turn rate is the aircraft's."""
    from uavfleet.errors import InputError, require
    from uavfleet.vehicles import aircraft as ac

    name = aircraft or "c172x"
    why = ac.problem(name)
    if why is not None:
        raise InputError(f"--aircraft: {why}")
    require("jsbsim", "jsbsim")
    t = ac.AIRCRAFT[name]
    v = 0.5 * (t.min_speed_mps + t.max_speed_mps) if speed_mps is None else speed_mps
    if not t.min_speed_mps <= v <= t.max_speed_mps:
        raise InputError(
            f"--speed: the {name} flies at {t.min_speed_mps:g}-{t.max_speed_mps:g} m/s, got {v:g}"
        )
    if turn_rate_dps is not None:
        raise InputError(
            "--turn-rate-dps: a JSBSim aircraft turns as it does "
            f"({math.degrees(ac.turn_rate_rad_s(v)):.3g} deg/s at {v:g} m/s); leave it out"
        )
    return v, name


def parse_wind(text: str | None, airspeed_mps: float) -> tuple[float, float]:
    """``--wind SPEED@FROM`` (m/s @ compass degrees the wind blows from) as the air's east
    and north velocity (m/s); ``(0, 0)`` for None. A bad value is an
    :class:`~uavfleet.errors.InputError` naming ``--wind``."""
    import math

    from uavfleet.environment import WindConfig
    from uavfleet.errors import InputError

    if text is None:
        return (0.0, 0.0)
    speed_s, sep, from_s = text.partition("@")
    try:
        speed, from_deg = float(speed_s), float(from_s)
    except ValueError:
        speed = from_deg = math.nan
    if not sep or not (math.isfinite(speed) and math.isfinite(from_deg)):
        raise InputError(f"--wind: expected SPEED@FROM such as 5@270 (m/s @ deg), got {text!r}")
    if not 0.0 <= speed < airspeed_mps:
        raise InputError(
            f"--wind: {speed:g} m/s must be >= 0 and below the airspeed ({airspeed_mps:g} m/s)"
        )
    if not -360.0 <= from_deg <= 360.0:
        raise InputError(f"--wind: direction {from_deg:g} deg must be within [-360, 360]")
    return WindConfig(speed_mps=speed, from_deg=from_deg).steady_mps
