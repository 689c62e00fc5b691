"""Command-line interface: parses arguments, calls the api, writes files, maps errors.

Each command lives in its own module and registers itself on :data:`app`.
"""

from uavfleet.cli import commands as _commands  # noqa: F401  (registers the commands)
from uavfleet.cli.app import app, main, run

__all__ = ["app", "main", "run"]
