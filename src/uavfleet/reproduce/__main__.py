"""``python -m uavfleet.reproduce [DIR]``: redraw the README images in DIR (docs/images)."""

import sys

from uavfleet.reproduce.readme_images import write_readme_images

for p in write_readme_images(sys.argv[1] if len(sys.argv) > 1 else "docs/images"):
    print(f"wrote {p}")
