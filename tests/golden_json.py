"""Comparing a written results.json with a golden file: everything but the keys that move from run
to run (wall times, load averages, paths)."""

from __future__ import annotations

from collections.abc import Collection
from typing import Any


def without_keys(obj: Any, keys: Collection[str]) -> Any:
    """``obj`` (parsed JSON) with every ``keys`` entry of every object left out, at any depth."""
    if isinstance(obj, dict):
        return {k: without_keys(v, keys) for k, v in obj.items() if k not in keys}
    if isinstance(obj, list):
        return [without_keys(v, keys) for v in obj]
    return obj
