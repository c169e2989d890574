"""``pendubot realaigym score``'s work: RealAIGym's scores of trajectory CSVs
(:mod:`pendubot_gym.benchmarks.realaigym.scoring`), printed and written as strict JSON. It imports
the scoring alone (numpy), not the leaderboards' protocol and its policies, so that a file that
cannot be scored is answered at once. Its arguments and their checks:
:mod:`pendubot_gym.cli.args.realaigym`; the leaderboards: :mod:`pendubot_gym.cli.realaigym`."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.cli import common as cli

__all__ = ["cmd_score", "jsonable", "run", "write_json"]


def jsonable(d: dict[str, Any]) -> dict[str, Any]:
    """``d`` with its numbers as floats and its arrays left out (what JSON holds of a result)."""
    return {k: (float(v) if isinstance(v, (float, np.floating, int, np.integer)) else v) for k, v in d.items()
            if not isinstance(v, np.ndarray)}


def cmd_score(args: argparse.Namespace) -> dict[str, Any]:
    """Score trajectory CSVs in RealAIGym's layout (a file that is not one: a
    :class:`pendubot_gym.cli.common.UsageError` naming it)."""
    scored = ("success",) + sc.CRITERIA + ("score_v2_simulation", "score_v2_real_hardware", "score_v1")
    out = {}
    for f in args.files:
        with cli.user_errors(ValueError, prefix=f"{f}: "):
            res = sc.score_csv(f)
        out[str(f)] = jsonable(res)
        print(f"{f}")
        for key in scored:
            print(f"  {key:24s} {res[key]:.6g}")
    return out


def write_json(path: str | Path, out: dict[str, Any]) -> None:
    """``out`` as strict JSON at ``path``: NaN and Infinity are no JSON numbers and readers reject
    them, so results holding one are a :class:`pendubot_gym.cli.common.UsageError` and no file."""
    try:
        text = json.dumps(out, indent=2, allow_nan=False)
    except ValueError:
        bad = [k for k, v in _flat(out) if isinstance(v, float) and not math.isfinite(v)]
        raise cli.UsageError(f"--json {path}: not written, the results hold non-finite numbers "
                             f"({', '.join(bad[:5])})") from None
    Path(path).write_text(text + "\n")


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """Score the files of checked ``args`` (:func:`pendubot_gym.cli.args.realaigym.parse`)."""
    out = cmd_score(args)
    if args.json:
        write_json(args.json, out)
    return out


def _flat(d: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """``(dotted key, value)`` of every leaf of nested dicts and lists."""
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, (list, tuple)) else None
    if items is None:
        return [(prefix, d)]
    return [kv for k, v in items for kv in _flat(v, f"{prefix}.{k}" if prefix else str(k))]
