"""The reports' shared helpers: the number formatter, the markdown table, the CSV file, the figures."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from pendubot_gym.reporting import figures
from pendubot_gym.reporting.tables import MISSING, Column, columns_of, format_value, markdown_table, write_csv


@pytest.mark.parametrize(
    ("value", "kwargs", "text"),
    [
        # "auto": 3 significant digits below 1, 4 from 1 on, scientific outside [1e-3, 1e4)
        (0.123456, {}, "0.123"),
        (12.3456, {}, "12.35"),
        (1.5, {}, "1.5"),
        (0.0, {}, "0"),
        (5e-4, {}, "5.00e-04"),
        (-2e-5, {}, "-2.00e-05"),
        (12345.0, {}, "1.23e+04"),
        (np.float64(0.5), {}, "0.5"),
        (0.123456, {"digits": 2}, "0.12"),
        # "g" and "f"
        (412.34, {"style": "g"}, "412"),
        (0.75, {"style": "g"}, "0.75"),
        (0.005, {"digits": 4, "style": "f"}, "0.0050"),
        (1.0, {"digits": 0, "style": "f"}, "1"),
        # what is no number, and what is not a float
        (None, {}, MISSING),
        (math.nan, {}, MISSING),
        (math.inf, {"style": "f"}, MISSING),
        (None, {"missing": ""}, ""),
        ("3/4", {}, "3/4"),
        (7, {"style": "f"}, "7"),
        (np.int64(7), {}, "7"),
        (True, {}, "True"),
        (np.bool_(False), {}, "False"),
        ((1, 2), {}, "(1, 2)"),
    ],
)
def test_format_value(value, kwargs, text):
    assert format_value(value, **kwargs) == text


def test_format_value_refuses_an_unknown_style():
    with pytest.raises(ValueError, match="style"):
        format_value(1.0, style="e")


def test_markdown_table_columns_headers_and_cells():
    rows = [{"a": 1, "b": 0.5, "c": "x"}, {"a": 2, "c": "y|z", "d": None}]
    assert markdown_table(rows, [("a", "A"), "b", Column("c", "C", str.upper)]) == (
        "| A | b | C |\n"
        "|---|---|---|\n"
        "| 1 | 0.5 | X |\n"
        "| 2 | — | Y\\|Z |")  # a missing key prints as missing, a pipe cannot split its cell
    # every key of every row, in the order met
    assert markdown_table(rows).splitlines()[0] == "| a | b | c | d |"
    assert markdown_table(rows, ["b"], fmt=lambda v: "n" if v is None else "v").splitlines()[2:] == ["| v |", "| n |"]
    assert markdown_table([]) == "(no rows)" and markdown_table([], empty="") == ""


def test_columns_of_keeps_the_first_order():
    assert columns_of([{"b": 1, "a": 2}, {"c": 3, "a": 4}]) == ["b", "a", "c"]


def test_write_csv(tmp_path):
    rows = [{"a": 1, "b": 0.1 + 0.2, "skip": 9}, {"a": None, "c": "z"}]
    path = write_csv(tmp_path / "t.csv", rows, ["a", "b", "c"])
    text = path.read_text()
    assert text.splitlines() == ["a,b,c", "1,0.30000000000000004,", ",,z"]  # floats in full, None empty
    assert list(csv.DictReader(path.open()))[1] == {"a": "", "b": "", "c": "z"}
    assert write_csv(tmp_path / "u.csv", rows).read_text().splitlines()[0] == "a,b,skip,c"
    assert write_csv(tmp_path / "h.csv", [], ["a"]).read_text().splitlines() == ["a"]  # a header alone
    assert write_csv(tmp_path / "n.csv", []) is None and not (tmp_path / "n.csv").exists()


def test_figures_draw_off_screen_and_save_closes(tmp_path):
    plt = figures.pyplot()
    assert plt.get_backend().lower() == "agg"
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    path = figures.save(fig, tmp_path / "f.png", dpi=50, tight=True)
    assert path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
