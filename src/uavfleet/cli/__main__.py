"""``python -m uavfleet.cli ...`` = ``uavfleet ...``."""

from uavfleet.cli import main

main()
