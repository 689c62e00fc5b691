"""viz layer: pictures, animations, tables and reports drawn from a simulator trace.

Everything here reads a :class:`~uavfleet.sim.trace.Trace` (or a run directory); nothing
reaches back into the simulator. Matplotlib and pillow (the ``viz`` extra) are imported
only when a picture is drawn; without them a :class:`~uavfleet.errors.MissingExtraError`
names the extra to install.

- :mod:`~uavfleet.viz.mission_map`: ``plot_mission``, ``save_mission_png``,
  ``save_snapshots`` (the paper's Fig. 5)
- :mod:`~uavfleet.viz.timing`: ``timing_figure``, ``save_timing_png`` (Fig. 6)
- :mod:`~uavfleet.viz.assignment_table`: ``assignment_table`` (Table 2) as rows,
  Markdown or HTML
- :mod:`~uavfleet.viz.animate`: ``animate_mission`` (GIF, MP4 with ffmpeg)
- :mod:`~uavfleet.viz.report`: ``write_report`` (one self-contained HTML page)
"""

from uavfleet.viz.animate import animate_mission
from uavfleet.viz.assignment_table import AssignmentTable, assignment_table
from uavfleet.viz.mission_map import plot_mission, save_mission_png, save_snapshots
from uavfleet.viz.report import write_report
from uavfleet.viz.timing import save_timing_png, timing_figure

__all__ = [
    "AssignmentTable",
    "animate_mission",
    "assignment_table",
    "plot_mission",
    "save_mission_png",
    "save_snapshots",
    "save_timing_png",
    "timing_figure",
    "write_report",
]
