"""``uavfleet ground-station`` (fly a scenario with MAVLink vehicles) and ``uavfleet export``
(QGroundControl plans from a run directory, optionally uploaded to vehicles)."""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path
from typing import Any

import click

from uavfleet.cli.app import app


@app.command("ground-station")
@click.argument("scenario", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--link",
    "links",
    multiple=True,
    required=True,
    metavar="UAV=ADDRESS",
    help="A vehicle and its pymavlink address, e.g. uav1=udpin:127.0.0.1:14551 (repeat). "
    "A udpin link answers only the vehicle, from the first valid (signed) message of its "
    "system id on.",
)
@click.option(
    "--system-id",
    "system_ids",
    multiple=True,
    metavar="UAV=N",
    help="UAV's MAVLink system id (repeat).  [default: the id's trailing number, uav3 -> 3, "
    "else its place in the scenario]",
)
@click.option(
    "--key",
    "key_file",
    type=click.Path(dir_okay=False, path_type=Path),
    help="MAVLink 2 signing key file (mode 0600): every link signed, unsigned input refused.",
)
@click.option(
    "--signing-state",
    type=click.Path(file_okay=False, path_type=Path),
    help="Directory for the links' signing timestamps, kept across restarts so old packets "
    "cannot be replayed.  [default: KEY.state next to the key file]",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("out/flight"),
    show_default=True,
    help="Run directory to write at the end.",
)
@click.option(
    "--rate",
    type=click.FloatRange(min=0.01, max=1000.0),
    default=1.0,
    show_default=True,
    help="Mission seconds per wall second (must match the simulated vehicles' --rate).",
)
@click.option(
    "--lost-after",
    "lost_after_s",
    type=click.FloatRange(min=0.0, min_open=True),
    default=5.0,
    show_default=True,
    help="A vehicle silent this long (mission s) is lost; its task is renegotiated.",
)
@click.option(
    "--t-max",
    "t_max_s",
    type=click.FloatRange(min=0.0, min_open=True),
    help="Stop after this many mission seconds.  [default: the scenario's sim.t_max_s]",
)
@click.option(
    "--alt", "alt_m", type=float, default=100.0, show_default=True, help="Flight height (m)."
)
@click.option(
    "--connect-timeout",
    "connect_timeout_s",
    type=click.FloatRange(min=0.1),
    default=15.0,
    show_default=True,
    help="Wall seconds to wait for every vehicle's first position.",
)
@click.option("--no-picture", is_flag=True, help="Do not draw mission.png.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--quiet", is_flag=True, help="No status line per second.")
@click.option(
    "--web",
    metavar="HOST:PORT",
    help="Serve a live map of the flight here (e.g. 127.0.0.1:8080): positions, paths, "
    "tracks, link states, the assignment and the event log.",
)
def ground_station(
    scenario: Path,
    links: tuple[str, ...],
    system_ids: tuple[str, ...],
    key_file: Path | None,
    signing_state: Path | None,
    out: Path,
    rate: float,
    lost_after_s: float,
    t_max_s: float | None,
    alt_m: float,
    connect_timeout_s: float,
    no_picture: bool,
    as_json: bool,
    quiet: bool,
    web: str | None,
) -> None:
    """Fly SCENARIO with MAVLink 2 vehicles: negotiation, planning and guided go-to
    commands as in the simulator, against wall time.

    Headings: the scenario's are degrees counter-clockwise from east (as everywhere in
    uavfleet); what the vehicles send and get over MAVLink is compass (clockwise from
    north), converted at the link. Telemetry out of range (latitude beyond 90 deg, NaN) is
    dropped and counted in the summary. When the loop runs late (a loaded machine) it
    warns once, skips the late ticks' work so mission time stays the vehicles' time, and
    puts the worst lag in the summary.

    Ends when every task is done, at --t-max, or on Ctrl-C; then writes the run directory
    (trajectory.csv, events.jsonl, summary.json, scenario.yaml, mission.png), which
    `uavfleet report` and `uavfleet animate` read.
    """
    from uavfleet import api
    from uavfleet.cli.mission import format_summary
    from uavfleet.errors import InputError
    from uavfleet.link.ground_station import GroundStation, parse_link
    from uavfleet.link.signing import load_key

    sc = api.load_scenario(scenario)
    api.check_out_dir(out)  # an unusable --out is found before the flight, not after
    pairs = [parse_link(s) for s in links]
    urls: dict[str, str] = {}
    for uid, url in pairs:
        if uid in urls:
            raise InputError(f"--link: {uid} given twice")
        urls[uid] = url
    key = load_key(key_file) if key_file is not None else None
    if key_file is not None and signing_state is None:
        signing_state = key_file.with_name(key_file.name + ".state")
    sids: dict[str, int] = {}
    for text in system_ids:
        uid, sep, num = text.partition("=")
        if not sep or not num.strip().isdigit():
            raise InputError(f"--system-id: expected UAV=N (uav1=1), got {text!r}")
        sids[uid.strip()] = int(num)

    def status(line: str) -> None:
        click.echo(line, err=True)

    feed = server = None
    if web is not None:
        from uavfleet.web.app import LiveServer, parse_bind
        from uavfleet.web.feed import LiveFeed

        host, port = parse_bind(web)
        feed = LiveFeed(sc)
        server = LiveServer(feed, host, port).start()
        click.echo(f"live map at {server.url}", err=True)

    gs = GroundStation(
        sc,
        urls,
        key=key,
        rate=rate,
        lost_after_s=lost_after_s,
        t_max_s=t_max_s,
        alt_m=alt_m,
        connect_timeout_s=connect_timeout_s,
        status=None if quiet else status,
        system_ids=sids,
        signing_state=signing_state if key is not None else None,
        warn=status,
        observer=None if feed is None else feed.update,
    )

    def on_signal(signum: int, _frame: Any) -> None:
        gs.stop("interrupted" if signum == signal.SIGINT else "terminated")

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        if not quiet:
            click.echo(
                f"ground station: {sc.name}, {len(urls)} vehicles"
                f"{' (signed links)' if key else ''}, {rate:g}x time; waiting for positions",
                err=True,
            )
        trace = gs.run()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        gs.close()
        if server is not None:
            server.stop()
    api.write_outputs(trace, out, picture=not no_picture)
    summary = dict(trace.summary)
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    click.echo(f"wrote {out}/")
    click.echo(format_summary(summary))
    gs_sum = summary["ground_station"]
    clock = gs_sum["clock"]
    click.echo(
        f"  mission loop: worst lag {clock['worst_lag_s']:.2f} s, "
        f"{clock['skipped_ticks']} late ticks skipped"
    )
    for uid, st in gs_sum["links"].items():
        bad = sum(st["bad_telemetry"].values())
        click.echo(
            f"  link {uid:<8} {st['url']} (system {st['system_id']}): "
            f"{st['commands_sent']} commands sent, "
            f"{st['rejected']} messages rejected by signing"
            + (f", {bad} bad telemetry values dropped" if bad else "")
        )


@app.command("export")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--plan", "write_plan", is_flag=True, help="Write one QGroundControl .plan per UAV.")
@click.option(
    "--origin",
    metavar="LAT,LON[,ALT]",
    help="Geodetic origin of the local frame (default: the run's scenario origin).",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Where the .plan files go.  [default: DIR]",
)
@click.option(
    "--alt", "alt_m", type=float, default=100.0, show_default=True, help="Waypoint height (m)."
)
@click.option(
    "--end",
    type=click.Choice(["rtl", "loiter"]),
    default="rtl",
    show_default=True,
    help="How each mission ends after its last waypoint: return to launch, or circle it.",
)
@click.option(
    "--upload",
    "uploads",
    multiple=True,
    metavar="UAV=ADDRESS",
    help="Send UAV's mission, fence and rally point to the vehicle at ADDRESS (repeat): "
    "uav1=udpin:127.0.0.1:14551 for a `uavfleet sim-vehicle --id uav1` as started by default.",
)
@click.option(
    "--key",
    "key_file",
    type=click.Path(dir_okay=False, path_type=Path),
    help="MAVLink 2 signing key file for --upload (mode 0600).",
)
@click.option(
    "--timeout",
    "timeout_s",
    type=click.FloatRange(min=0.01),
    default=1.0,
    show_default=True,
    help="Upload: seconds to wait for each answer before resending.",
)
@click.option(
    "--retries", type=click.IntRange(0, 100), default=5, show_default=True, help="Upload resends."
)
def export(
    run_dir: Path,
    write_plan: bool,
    origin: str | None,
    out: Path | None,
    alt_m: float,
    end: str,
    uploads: tuple[str, ...],
    key_file: Path | None,
    timeout_s: float,
    retries: int,
) -> None:
    """Export the missions flown or simulated in run directory DIR: QGroundControl .plan
    files (--plan: a takeoff, the waypoints, then return to launch; geoFence with the
    no-fly zones; rally point) and/or MAVLink uploads.

    A `uavfleet sim-vehicle --id uav1` sends to port 14551 by default, so listen there:
    --upload uav1=udpin:127.0.0.1:14551 (a vehicle started with --url udpin:HOST:PORT
    listens instead: --upload uav1=udpout:HOST:PORT).
    """
    from uavfleet.errors import InputError
    from uavfleet.io.files import atomic_write_text
    from uavfleet.io.geo import GeoOrigin
    from uavfleet.link.export import origin_for, plans_from_trace, upload_plans
    from uavfleet.link.ground_station import parse_link
    from uavfleet.link.signing import load_key
    from uavfleet.link.vehicle_link import LinkError
    from uavfleet.sim.trace import read_run

    if not write_plan and not uploads:
        raise InputError("export: nothing to do; give --plan and/or --upload UAV=ADDRESS")
    trace = read_run(run_dir)
    geo = origin_for(trace, GeoOrigin.parse(origin) if origin else None)
    plans = plans_from_trace(trace, geo, alt_m=alt_m, end=end)
    if write_plan:
        dest = out or run_dir
        dest.mkdir(parents=True, exist_ok=True)
        for uid, plan in sorted(plans.items()):
            path = dest / f"{uid}.plan"
            atomic_write_text(path, plan.to_json())
            click.echo(f"wrote {path} ({len(plan.waypoints)} waypoints, {len(plan.no_fly)} no-fly)")
    if uploads:
        urls = dict(parse_link(s) for s in uploads)
        key = load_key(key_file) if key_file is not None else None
        results = upload_plans(
            plans,
            urls,
            geo,
            key=key,
            timeout_s=timeout_s,
            retries=retries,
            report=lambda r: click.echo(r.line()),
        )
        failed = [r.uav for r in results if not r.ok]
        if failed:
            raise LinkError(f"upload failed for {', '.join(failed)}")
    sys.stdout.flush()
