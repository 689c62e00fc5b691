"""The click group every command registers on, and the error → exit-status mapping.

Exit status: 0 success, 2 bad input (any :class:`~uavfleet.errors.UAVFleetError`, or a
usage error), 1 an internal error (a bug: set ``UAVFLEET_DEBUG=1`` for the traceback).
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Sequence

import click

from uavfleet import __version__
from uavfleet.errors import ScenarioError, UAVFleetError


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="uavfleet")
def app() -> None:
    """Plan and run missions for teams of UAVs: task assignment, path planning and
    collision avoidance in dynamic environments."""


def report_error(exc: UAVFleetError) -> None:
    if isinstance(exc, ScenarioError):
        click.echo(exc.report(), err=True)
    else:
        click.echo(f"error: {exc}", err=True)


def run(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit status (never raises for bad input)."""
    try:
        # without standalone mode click returns a command's ``ctx.exit(n)`` status
        status = app.main(args=list(argv) if argv is not None else None, standalone_mode=False)
    except UAVFleetError as exc:
        report_error(exc)
        return 2
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return 130
    except click.ClickException as exc:
        exc.show()
        return 2
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except (BrokenPipeError, KeyboardInterrupt):
        return 130
    except Exception as exc:  # a bug: say so, briefly
        click.echo(f"internal error: {type(exc).__name__}: {exc}", err=True)
        if os.environ.get("UAVFLEET_DEBUG"):
            traceback.print_exc()
        else:
            click.echo("(set UAVFLEET_DEBUG=1 for the traceback)", err=True)
        return 1
    return status if isinstance(status, int) else 0


def main() -> None:
    sys.exit(run())
