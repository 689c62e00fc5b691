"""The live map: a web page served by the process that flies or replays a mission.

:class:`~uavfleet.web.feed.LiveFeed` holds what the page shows (fed tick by tick),
:mod:`uavfleet.web.app` serves it (Starlette + uvicorn, Server-Sent Events; the ``web``
extra), :func:`~uavfleet.web.replay.replay` feeds a finished trace at a chosen speed.
"""

from uavfleet.web.feed import LiveFeed

__all__ = ["LiveFeed"]
