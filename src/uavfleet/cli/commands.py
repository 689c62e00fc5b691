"""Imports every command module so that each registers itself on the group."""

# One import per command module; keep sorted.
from uavfleet.cli import campaign as _campaign  # noqa: F401
from uavfleet.cli import generate as _generate  # noqa: F401
from uavfleet.cli import gis_commands as _gis_commands  # noqa: F401
from uavfleet.cli import ground as _ground  # noqa: F401
from uavfleet.cli import link_commands as _link_commands  # noqa: F401
from uavfleet.cli import mission as _mission  # noqa: F401
from uavfleet.cli import negotiate_node as _negotiate_node  # noqa: F401
from uavfleet.cli import plan as _plan  # noqa: F401
from uavfleet.cli import reproduce as _reproduce  # noqa: F401
from uavfleet.cli import validate as _validate  # noqa: F401
from uavfleet.cli import viz_commands as _viz_commands  # noqa: F401
from uavfleet.cli import web_commands as _web_commands  # noqa: F401
