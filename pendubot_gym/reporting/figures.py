"""The reports' figures: the one place that picks matplotlib's backend, and saving a figure.

Reports write PNG files and never open a window, so matplotlib runs on its non-interactive
``Agg`` backend, chosen here before pyplot is first imported by any report.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["pyplot", "save"]


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the ``Agg`` backend."""
    # matplotlib is optional (the render extra): imported when a figure is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: str | Path, dpi: int = 110, tight: bool = False) -> Path:
    """Write ``fig`` to ``path`` (PNG at ``dpi``; ``tight``: ``tight_layout`` first) and close it."""
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return Path(path)
