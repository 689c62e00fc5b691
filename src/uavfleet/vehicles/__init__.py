"""vehicles layer."""
