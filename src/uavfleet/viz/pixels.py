"""From data coordinates to pixels: render a figure and read the colour where something is.

Used by the golden image checks: a point in data units (m, or s and ms on a chart) goes
through the axes transform to display pixels (origin bottom-left), which become a row and
column of the rendered RGB array (origin top-left).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def render_rgb(fig: Figure) -> npt.NDArray[np.uint8]:
    """Draw ``fig`` on its Agg canvas and return its (height, width, 3) RGB pixels."""
    canvas: Any = fig.canvas
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    return np.array(rgba[..., :3], dtype=np.uint8)


def pixel_of(ax: Axes, x: float, y: float, height_px: int) -> tuple[int, int]:
    """(row, column) of the data point (x, y) of ``ax`` in an image ``height_px`` tall."""
    dx, dy = ax.transData.transform((x, y))
    return (int(np.rint(height_px - dy)), int(np.rint(dx)))


def hex_rgb(colour: str) -> npt.NDArray[np.int64]:
    """``#rrggbb`` → array of three 0–255 ints."""
    c = colour.lstrip("#")
    return np.array([int(c[i : i + 2], 16) for i in (0, 2, 4)], dtype=np.int64)


def near_colour(
    img: npt.NDArray[np.uint8], row: int, col: int, colour: str, tol: int = 40, radius: int = 1
) -> bool:
    """Whether a pixel within ``radius`` of (row, col) is within ``tol`` (per channel) of
    ``colour``."""
    h, w = img.shape[:2]
    r0, r1 = max(0, row - radius), min(h, row + radius + 1)
    c0, c1 = max(0, col - radius), min(w, col + radius + 1)
    patch = img[r0:r1, c0:c1].astype(np.int64)
    if patch.size == 0:
        return False
    diff = np.abs(patch - hex_rgb(colour)).max(axis=-1)
    return bool((diff <= tol).any())
