"""uavfleet: task assignment, path planning and collision avoidance for teams of UAVs.

Layers (each imports only those to its right): cli/viz/io/link → api → sim →
planning · assignment · avoidance → world → geometry.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
