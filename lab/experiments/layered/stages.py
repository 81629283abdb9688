"""``stages.json`` of a layered run: the stages that finished (a cache: deleting it costs re-checks only)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError
from ers7.files import atomic_write

__all__ = ["Stages"]


class Stages:
    """``stages.json``: what finished, written atomically after each stage."""

    def __init__(self, run_dir: Path) -> None:
        self.path = run_dir / "stages.json"
        try:
            self.done = json.loads(self.path.read_text(encoding="utf-8")) if self.path.exists() else {}
            if not isinstance(self.done, dict):
                raise ValueError("not an object")
        except (OSError, ValueError) as e:
            raise ConfigError(f"{self.path}: unreadable ({e}); delete it and resume (stages are re-checked)") from e

    def mark(self, name: str, info: Mapping[str, Any]) -> None:
        self.done[name] = dict(info)
        atomic_write(self.path, json.dumps(self.done, indent=2, sort_keys=True))
