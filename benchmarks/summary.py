"""What the small benchmarks share: their result printed and written as JSON with the
machine and the date."""

import json
import os
import platform
import time
from pathlib import Path


def write(result: dict, out) -> None:
    """Print ``result`` a line per key and write it, with the machine and the date, to
    ``out`` (JSON)."""
    result = {
        **result,
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    for key, value in result.items():
        print(f"{key:42s} {value:.3f}" if isinstance(value, float) else f"{key:42s} {value}")
    Path(out).write_text(json.dumps(result, indent=2) + "\n")
