"""Where the shipped scenarios live (``scenarios/`` at the top of the source tree)."""

from __future__ import annotations

from pathlib import Path

SCENARIOS_DIR = Path(__file__).resolve().parents[1] / "scenarios"
