"""Imports every command module so that each registers itself on the group."""

# One import per command module; keep sorted.
