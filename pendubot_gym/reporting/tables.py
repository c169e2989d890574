"""The reports' tables: one number formatter, one markdown-table writer, one CSV writer.

Every report prints its numbers through :func:`format_value` (a column may ask for another
style), writes its markdown tables with :func:`markdown_table` and its CSV files with
:func:`write_csv`, so that a missing value, a count or a fraction looks the same in every report.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

__all__ = ["MISSING", "Column", "format_value", "markdown_table", "write_csv", "columns_of"]

#: What a table shows where there is no number (``None``, NaN or an infinity).
MISSING = "—"

Style = Literal["auto", "g", "f"]


def format_value(v: Any, digits: int = 3, style: Style = "auto", missing: str = MISSING) -> str:
    """One table cell.

    ``None`` and non-finite floats print as ``missing``; strings as they are; booleans as
    ``True`` / ``False``; integers (counts) as integers. Other numbers by ``style``:

    * ``"auto"``: ``digits`` significant digits below 1 and ``digits + 1`` from 1 on (a time of
      12.35 s keeps its hundredths as 0.123 does its thousandths), scientific with two decimals
      below 1e-3 and from 1e4 on (0 prints as ``0``);
    * ``"g"``: ``digits`` significant digits (Python's ``g`` format);
    * ``"f"``: ``digits`` decimals.

    Anything else prints as ``str(v)``.
    """
    if v is None:
        return missing
    if isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if not isinstance(v, (float, np.floating)):
        return str(v)
    if not math.isfinite(v):
        return missing
    if style == "f":
        return f"{v:.{digits}f}"
    if style == "g":
        return f"{v:.{digits}g}"
    if style != "auto":
        raise ValueError(f"style must be 'auto', 'g' or 'f', got {style!r}")
    a = abs(v)
    if a != 0 and (a < 1e-3 or a >= 1e4):
        return f"{v:.2e}"
    return f"{v:.{digits}g}" if a < 1 else f"{v:.{digits + 1}g}"


@dataclass(frozen=True)
class Column:
    """A table column: the row key it shows, its header (the key if ``None``) and how its cells
    print (the table's formatter if ``None``)."""

    key: str
    header: str | None = None
    format: Callable[[Any], str] | None = None

    @property
    def title(self) -> str:
        return self.key if self.header is None else self.header


ColumnSpec = str | tuple[str, str] | Column


def _column(spec: ColumnSpec) -> Column:
    if isinstance(spec, Column):
        return spec
    if isinstance(spec, str):
        return Column(spec)
    key, header = spec
    return Column(key, header)


def columns_of(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Every key of ``rows``, in the order met (the first row's first)."""
    keys: dict[str, None] = {}
    for r in rows:
        keys.update(dict.fromkeys(r))
    return list(keys)


def markdown_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[ColumnSpec] | None = None,
                   fmt: Callable[[Any], str] = format_value, empty: str = "(no rows)") -> str:
    """A GitHub markdown table of ``rows``, lines joined by ``\\n`` without a final one.

    ``columns``: the keys shown (a key, a ``(key, header)`` pair or a :class:`Column` each);
    ``None``: every key of the rows, in the order met. A cell is ``fmt`` of the row's value (or
    of ``None`` where the row lacks the key), with any ``|`` escaped so that it cannot split the
    cell. No rows: the line ``empty``.
    """
    if not rows:
        return empty
    cols = [_column(c) for c in (columns if columns is not None else columns_of(rows))]
    lines = ["| " + " | ".join(c.title for c in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = ((c.format or fmt)(r.get(c.key)).replace("|", "\\|") for c in cols)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> Path | None:
    """Write ``rows`` to the CSV file ``path``: a header line, then one line per row.

    ``columns``: the keys written, in order (a row's other keys are left out); ``None``: every
    key of the rows, in the order met. Missing values and ``None`` are empty cells; numbers are
    written in full (``repr`` of a float). With no rows and no ``columns`` nothing is written and
    ``None`` returned (there is no header to write); else the path.
    """
    keys = list(columns) if columns is not None else columns_of(rows)
    if not keys:
        return None
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path
