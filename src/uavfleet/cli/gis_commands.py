"""``export-geo``: a run directory as GeoJSON and/or KML in lat/lon, for GIS tools."""

from __future__ import annotations

from pathlib import Path

import click

from uavfleet.cli.app import app


@app.command("export-geo")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--geojson",
    "geojson_out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write a GeoJSON FeatureCollection here ([lon, lat] positions, RFC 7946).",
)
@click.option(
    "--kml", "kml_out", type=click.Path(dir_okay=False, path_type=Path), help="Write KML here."
)
@click.option(
    "--origin",
    metavar="LAT,LON[,ALT]",
    help="Geodetic origin of the local frame (default: the run's scenario origin).",
)
@click.option(
    "--alt",
    "alt_m",
    type=click.FloatRange(-1000.0, 100000.0),
    default=100.0,
    show_default=True,
    help="Height of tracks and plans above home (m).",
)
def export_geo(
    run_dir: Path,
    geojson_out: Path | None,
    kml_out: Path | None,
    origin: str | None,
    alt_m: float,
) -> None:
    """Export run directory DIR in latitude/longitude: obstacles (with their altitude
    limits), pop-ups, tasks (who completed them, when), every UAV's flown track and its
    planned paths, each a feature with a `kind` property.

    \b
    Example:
      uavfleet export-geo out/nofly --geojson out/nofly/run.geojson --kml out/nofly/run.kml
    """
    from uavfleet.errors import InputError
    from uavfleet.io.files import atomic_write_text
    from uavfleet.io.geo import GeoOrigin
    from uavfleet.io.gis import to_geojson, to_kml
    from uavfleet.sim.trace import read_run

    if geojson_out is None and kml_out is None:
        raise InputError("export-geo: nothing to do; give --geojson FILE and/or --kml FILE")
    trace = read_run(run_dir)
    geo = GeoOrigin.parse(origin) if origin else None
    sc = trace.scenario
    if geo is None and sc is not None and sc.origin is not None:
        geo = GeoOrigin.of(sc.origin)
    if geo is None:
        raise InputError(
            "the run's scenario has no origin: give --origin LAT,LON (the point of the local "
            "frame's (0, 0)) to place it on the earth"
        )
    texts = []
    if geojson_out is not None:
        texts.append((geojson_out, to_geojson(trace, geo, alt_m=alt_m)))
    if kml_out is not None:
        texts.append((kml_out, to_kml(trace, geo, alt_m=alt_m)))
    for path, text in texts:
        atomic_write_text(path, text)
        click.echo(f"wrote {path}")
