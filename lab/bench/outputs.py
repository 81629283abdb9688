"""Where a bench's command line writes its result: the JSON, its markdown table beside it (.md),
and a figure if it draws one (.png) -- each written atomically, so a crash leaves the old file
or the new one, never half of either."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Mapping

from ers7.files import atomic_write


def write_result(out: str | Path, result: Mapping[str, Any], table: str,
                 figure: Callable[[Mapping[str, Any], Path], Any] | None = None) -> Path:
    """Write ``result`` to ``out`` (JSON), ``table`` to ``out.md``, and ``figure(result, out.png)``."""
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, (json.dumps(result, indent=1) + "\n").encode())
    atomic_write(path.with_suffix(".md"), (table + "\n").encode())
    if figure is not None:
        figure(result, path.with_suffix(".png"))
    return path
