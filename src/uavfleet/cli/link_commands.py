"""Commands at the real-aircraft edge: ``import-zones`` and ``sim-vehicle``.

They only parse arguments, call :mod:`uavfleet.io` / :mod:`uavfleet.link`, write files
and print; errors are :class:`~uavfleet.errors.UAVFleetError` (exit status 2).
"""

from __future__ import annotations

from pathlib import Path

import click

from uavfleet.cli.app import app


@app.command("import-zones")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--origin",
    metavar="LAT,LON[,ALT]",
    help="Origin of the local frame (deg, deg, m). Default: the centroid of the zones.",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the YAML here (all or nothing) instead of standard output.",
)
def import_zones(file: Path, origin: str | None, out: Path | None) -> None:
    """Turn no-fly zones from FILE (.geojson or .kml) into scenario obstacles.

    Prints a scenario fragment with `origin:` and `obstacles:` in local east-north metres.
    """
    from uavfleet.io.geo import GeoOrigin
    from uavfleet.io.zones import default_origin, obstacles_yaml, read_zones, zones_to_obstacles

    geo_origin = GeoOrigin.parse(origin) if origin else None
    zones = read_zones(file)
    how = "given"
    if geo_origin is None:
        geo_origin = default_origin(zones)
        how = "centroid of the zones"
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
