"""Golden numbers that hold on any machine: a fingerprint of a result, compared with tolerances.

A result's last bits depend on the CPU it ran on: NumPy picks its ``sin``, ``exp``, ``tanh``
kernels by the CPU's instruction sets (AVX-512 or AVX2), LAPACK and torch their matrix kernels,
so a seeded run recorded on one machine and repeated on another differs by about 1e-16 relative
in its first steps and, through the dynamics, by up to about 1e-11 after a few hundred (seen: a
recording machine with AVX-512 against the same one with NumPy's AVX-512 kernels switched off,
``NPY_DISABLE_CPU_FEATURES``). A SHA-256 of the bytes only holds on the machine that wrote it.
Bit-for-bit checks therefore stay inside one run (single against batched env, serial against
threaded loop, before against after in the same process); against a recording the tests compare
:func:`fingerprint` s with :func:`mismatches`:

* every integer, boolean, string, dtype, shape, key and the place of every non-finite number
  exactly (success flags, step counts, substep numbers);
* the finite floats by their count, sum, sum of magnitudes, root-sum-square, least and largest
  value and 16 evenly spaced samples, each within ``RTOL`` of its scale (the larger of its size
  and the values' root mean square) plus ``ATOL`` (float32 values within ``RTOL32``: a float64
  that moved in its last bits can round to the neighbouring float32).

``RTOL = ATOL = 1e-9`` (in the quantity's own unit: rad, rad/s, N m, s, reward) is a hundred
times the spread seen across CPUs, and a million times smaller than the smallest change of the
physics a test cares for (a friction or inertia changed by 0.1 % moves these trajectories by
1e-4 and more within a second); ``RTOL32 = 1e-6`` is 8 float32 ulps. Results that run a
friction law fitted at run time (``dynamics.friction.atan_law_coefficients``, least squares:
its coefficients differ by up to about 3e-8 relative between machines, the results by about
2e-8) are compared within ``RTOL_FITTED = 1e-6``, still a thousand times below a 0.1 % change.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

import numpy as np

RTOL = 1e-9
ATOL = 1e-9
RTOL32 = 1e-6
RTOL_FITTED = 1e-6
SAMPLES = 16


def _walk(value: Any, exact: list[str], f64: list[np.ndarray], f32: list[np.ndarray]) -> None:
    """Split ``value`` into its exact part (text) and its finite floats (by precision)."""
    if isinstance(value, dict):
        exact.append("{")
        for key in sorted(value, key=str):
            exact.append(repr(key))
            _walk(value[key], exact, f64, f32)
        exact.append("}")
    elif isinstance(value, list | tuple):
        exact.append(f"[{len(value)}")
        for item in value:
            _walk(item, exact, f64, f32)
        exact.append("]")
    elif isinstance(value, np.ndarray | np.generic) and np.asarray(value).dtype.kind in "fc":
        a = np.asarray(value)
        if a.dtype.kind == "c":
            _walk([a.real, a.imag], exact, f64, f32)
            return
        exact.append(f"{a.dtype.str}{a.shape}")
        flat = a.ravel()
        bad = ~np.isfinite(flat)
        if bad.any():
            exact.append(f"nonfinite{np.flatnonzero(bad).tolist()}{flat[bad].tolist()}")
        (f32 if a.dtype.itemsize <= 4 else f64).append(flat[~bad].astype(np.float64))
    elif isinstance(value, np.ndarray | np.generic):
        a = np.asarray(value)
        exact.append(f"{a.dtype.str}{a.shape}{a.ravel().tolist()}")
    elif isinstance(value, float):
        if math.isfinite(value):
            exact.append("float")
            f64.append(np.array([value]))
        else:
            exact.append(repr(value))
    else:
        exact.append(repr(value))


def _summary(parts: list[np.ndarray]) -> list[float]:
    x = np.concatenate(parts) if parts else np.zeros(0)
    if x.size == 0:
        return [0.0]
    idx = np.unique(np.linspace(0, x.size - 1, SAMPLES).round().astype(int))
    with np.errstate(over="ignore"):
        return [float(x.size), float(x.sum()), float(np.abs(x).sum()), float(math.sqrt(float(np.square(x).sum()))),
                float(x.min()), float(x.max()), *map(float, x[idx])]


def fingerprint(value: Any) -> dict[str, Any]:
    """``{"exact": SHA-256 of the exact part, "f64": summary, "f32": summary}`` of ``value``
    (arrays, numbers, strings and nested lists, tuples and dicts of them)."""
    exact: list[str] = []
    f64: list[np.ndarray] = []
    f32: list[np.ndarray] = []
    _walk(value, exact, f64, f32)
    return {"exact": hashlib.sha256("\n".join(exact).encode()).hexdigest(), "f64": _summary(f64),
            "f32": _summary(f32)}


def _close(got: list[float], want: list[float], rtol: float) -> bool:
    """Summaries equal in count, each statistic within ``rtol`` of its scale plus ``ATOL`` (the two
    sums: ``ATOL`` per value; the sum, which may cancel, scaled by the sum of magnitudes)."""
    if len(got) != len(want) or got[0] != want[0]:
        return False
    if len(got) == 1:
        return True
    g, w = np.array(got[1:]), np.array(want[1:])
    n = want[0]
    # each value against the larger of its own size and the values' root mean square (a sample
    # near zero of a quantity of size 1 is held to 1e-9 of 1, not of itself)
    scale = np.maximum(np.abs(w), w[2] / math.sqrt(n))
    scale[:3] = w[1], w[1], w[2]
    atol = np.full(w.size, ATOL)
    atol[:3] = ATOL * np.array([n, n, math.sqrt(n)])
    return bool(np.all(np.abs(g - w) <= rtol * scale + atol))


def mismatches(got: dict[str, Any], stored: dict[str, dict[str, Any]],
               fitted: Any = lambda name: False) -> list[str]:
    """Names whose fingerprint in ``got`` (name: value) differs from ``stored`` (name:
    fingerprint) beyond the tolerances above, with what differs; names missing from ``got`` too.
    ``fitted(name)``: whether the result runs a friction law fitted at run time (``RTOL_FITTED``)."""
    out = []
    for name, want in stored.items():
        if name not in got:
            out.append(f"{name}: missing")
            continue
        have = fingerprint(got[name])
        if have["exact"] != want["exact"]:
            out.append(f"{name}: an exact part (integers, flags, shapes, non-finite places) differs")
        elif not _close(have["f64"], want["f64"], RTOL_FITTED if fitted(name) else RTOL):
            out.append(f"{name}: float64 values differ: {have['f64'][:6]} against {want['f64'][:6]}")
        elif not _close(have["f32"], want["f32"], RTOL32):
            out.append(f"{name}: float32 values differ: {have['f32'][:6]} against {want['f32'][:6]}")
    return out


def write(path: Any, values: dict[str, Any], note: str, digests: dict[str, str] | None = None,
          recorded: dict[str, str] | None = None, allowed: Any = ()) -> None:
    """Write the fingerprints of ``values`` to ``path`` (JSON), with ``note`` saying how; with
    ``digests`` (today's SHA-256 of each value) and ``recorded`` (the old code's), only when they
    agree for every recorded name but those in ``allowed`` (listed in the file as
    ``not_reproduced_here``): the numbers written are then the old code's, bit for bit."""
    data: dict[str, Any] = {"note": note}
    if recorded is not None:
        differ = sorted(k for k in recorded if (digests or {}).get(k) != recorded[k])
        if differ and not allowed:
            raise SystemExit(f"not written: on this machine today's code does not reproduce the recorded digests "
                             f"of {differ}")
        unexpected = sorted(set(differ) - set(allowed))
        if unexpected:
            raise SystemExit(f"not written: today's code does not reproduce the recorded digests of {unexpected}")
        data["not_reproduced_here"] = differ
    data["fingerprints"] = {k: fingerprint(v) for k, v in sorted(values.items())}
    path.write_text(json.dumps(data, indent=1) + "\n")


def read(path: Any) -> dict[str, dict[str, Any]]:
    """The fingerprints written by :func:`write`."""
    return json.loads(path.read_text())["fingerprints"]
