"""Staging namespace for experimental features: decentralised negotiation over a message bus.

Nothing here is part of the stable API yet; names and message formats may change. The bus
needs the optional ``bus`` extra (eclipse-zenoh); importing this package does not.

- :mod:`uavfleet.distributed.bus`: a tiny JSON transport over zenoh (peer mode, loopback TCP).
- :mod:`uavfleet.distributed.negotiation_node`: one UAV's negotiation (paper §3) as its own
  process, in epochs over a membership view all members agreed on (its command line is
  ``uavfleet negotiate-node``, :mod:`uavfleet.cli.negotiate_node`).
"""
