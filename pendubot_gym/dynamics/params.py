"""Physical parameters of the pendubot, named presets and the lumped model ``th1..th5``.

Coordinates follow Eom & Chwa (2015): ``qa`` is the actuated (shoulder) link angle measured
from the horizontal, ``qu`` the unactuated (elbow) angle relative to link 1; hanging at rest is
``(qa, qu) = (-pi/2, 0)``, upright ``(pi/2, 0)``. Inertias ``I1, I2`` are about each link's
centre of mass (kg m^2); lengths in m, masses in kg, ``g`` in m/s^2.

The lumped parameters (paper, section II-A) are::

    th1 = m1 lc1^2 + m2 l1^2 + I1      th2 = m2 lc2^2 + I2      th3 = m2 l1 lc2
    th4 = (m1 lc1 + m2 l1) g            th5 = m2 lc2 g

Motor rotors (optional, zero by default) add constants to the mass matrix. A geared motor at
joint ``j`` has a rotor of inertia ``Irj`` (kg m^2, about its own axis) turning ``grj`` times as
fast as the joint, relative to the body that carries the motor's housing. The shoulder motor's
housing sits on the base, so its rotor adds ``gr1^2 Ir1`` to ``M11``. A motor at the elbow (a
passive motor left on the rig, as on RealAIGym's C.1 pendubot) is carried by link 1: its rotor
turns at ``dqa - gr2 dqu`` in the base frame (the sign convention of RealAIGym's plant: the
rotor counter-rotates), so its kinetic energy ``Ir2 (dqa - gr2 dqu)^2 / 2`` adds::

    M11 += gr1^2 Ir1 + Ir2      M12 += -gr2 Ir2      M22 += gr2^2 Ir2      (see :attr:`PendubotParams.rotor`)

The rotor terms are constants, so they add no Coriolis or gravity terms.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PendubotParams", "PRESETS", "resolve_params", "plant_problem", "mass_matrix_condition",
           "MIN_MASS_MATRIX_CONDITION"]

#: Smallest ``det M / (M11 M22)`` accepted (at ``qu = 0`` and, with rotors, at ``cos qu = +-1``):
#: below, the mass matrix is so nearly singular that the kernel's ``det M``, a sum of terms of
#: the size of ``M11 M22``, loses most of its digits to rounding.
MIN_MASS_MATRIX_CONDITION = 1e-9


@dataclass(frozen=True)
class PendubotParams:
    """Physical parameters of a pendubot (SI units; link inertias about the centres of mass).

    ``l2`` is the length of link 2. It does not enter the dynamics (only ``lc2`` does); it is
    used for drawing and for the end-effector height. When omitted it is ``2 * lc2``.

    ``Ir1, gr1`` (shoulder) and ``Ir2, gr2`` (elbow) are the motors' rotor inertias (kg m^2,
    ``>= 0``, default 0: no rotor) and gear ratios (rotor turns per joint turn, ``> 0``, default
    1); see the module docstring for the terms they add to the mass matrix.
    """

    m1: float
    m2: float
    l1: float
    lc1: float
    lc2: float
    I1: float
    I2: float
    g: float = 9.8
    l2: float | None = None
    Ir1: float = 0.0
    gr1: float = 1.0
    Ir2: float = 0.0
    gr2: float = 1.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "l2" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"params.{field.name} must be a real number, got {value!r}")
            try:
                number = float(value)
            except OverflowError:  # an int beyond the float range
                number = math.inf
            if not math.isfinite(number):
                raise ValueError(f"params.{field.name} must be finite, got {value!r}")
            object.__setattr__(self, field.name, number)
        if self.l2 is None:
            object.__setattr__(self, "l2", 2.0 * self.lc2)
        for name in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g", "l2"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"params.{name} must be > 0, got {getattr(self, name)!r}")
        if self.lc1 > self.l1:
            raise ValueError(
                f"params.lc1 (centre of mass of link 1, {self.lc1} m) must lie on the link: "
                f"0 < lc1 <= l1 = {self.l1} m"
            )
        if self.lc2 > self.l2:
            raise ValueError(
                f"params.lc2 (centre of mass of link 2, {self.lc2} m) must lie on the link: "
                f"0 < lc2 <= l2 = {self.l2} m"
            )
        # rotors (finiteness is checked above with every field)
        for name in ("Ir1", "Ir2"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"params.{name} (rotor inertia, kg m^2) must be >= 0, got {getattr(self, name)!r}")
        for name in ("gr1", "gr2"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"params.{name} (gear ratio) must be > 0, got {getattr(self, name)!r}")
        for j in (1, 2):
            try:
                reflected = getattr(self, f"gr{j}") ** 2 * getattr(self, f"Ir{j}")
            except OverflowError:
                reflected = math.inf
            if not math.isfinite(reflected):
                raise ValueError(f"params.gr{j}: the rotor's reflected inertia gr{j}^2 Ir{j} is not finite")

    @property
    def theta(self) -> np.ndarray:
        """Lumped parameters ``(th1, th2, th3, th4, th5)``, float64 of shape ``(5,)``."""
        m1, m2, l1, lc1, lc2, I1, I2, g = (
            self.m1, self.m2, self.l1, self.lc1, self.lc2, self.I1, self.I2, self.g,
        )
        return np.array(
            [
                m1 * lc1**2 + m2 * l1**2 + I1,
                m2 * lc2**2 + I2,
                m2 * l1 * lc2,
                (m1 * lc1 + m2 * l1) * g,
                m2 * lc2 * g,
            ],
            dtype=np.float64,
        )

    @property
    def rotor(self) -> np.ndarray:
        """The rotors' constant additions to the mass matrix ``(dM11, dM12, dM22)`` (kg m^2),
        float64 ``(3,)``: ``(gr1^2 Ir1 + Ir2, -gr2 Ir2, gr2^2 Ir2)``; all zero without rotors."""
        return np.array(
            [self.gr1**2 * self.Ir1 + self.Ir2, 0.0 - self.gr2 * self.Ir2, self.gr2**2 * self.Ir2],
            dtype=np.float64,
        )

    def replace(self, **changes: float) -> PendubotParams:
        """A copy with some fields changed (validated again).

        When ``lc2`` changes and ``l2`` was the default ``2 * lc2``, ``l2`` follows it."""
        if "lc2" in changes and "l2" not in changes and self.l2 == 2.0 * self.lc2:
            changes["l2"] = None
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> PendubotParams:
        """Build from a mapping; unknown keys raise ``ValueError`` naming them."""
        unknown = sorted((k for k in mapping if k not in cls.field_names()), key=repr)
        if unknown:
            raise ValueError(f"params: unknown physical parameter(s) {unknown}; known: {list(cls.field_names())}")
        missing = sorted({"m1", "m2", "l1", "lc1", "lc2", "I1", "I2"} - set(mapping))
        if missing:
            raise ValueError(f"params: missing physical parameter(s) {missing}")
        return cls(**dict(mapping))


def _dfki_c1() -> PendubotParams:
    """RealAIGym ``double_pendulum`` pendubot design C.1, model 1.0.

    Their inertias are about the joints; ours are about the centres of mass:
    ``I_com = I_joint - m r^2``. Their motor inertia (6.29e-5 kg m^2, gear ratio 6) is not part of
    this model: RealAIGym's leaderboards set it to zero as well.
    """
    m = (0.523, 0.626)
    r = (0.2, 0.256)
    i_joint = (0.0319, 0.0509)
    return PendubotParams(
        m1=m[0], m2=m[1], l1=0.2, lc1=r[0], lc2=r[1],
        I1=i_joint[0] - m[0] * r[0] ** 2, I2=i_joint[1] - m[1] * r[1] ** 2,
        g=9.81, l2=0.3,
    )


def _dfki_c1_hw() -> PendubotParams:
    """RealAIGym's real C.1 rig as DFKI identified it (``model_1.0``, the values of their
    ``model_parameters.yml`` at full precision), rotors included: one qdd100 motor type at both
    joints, ``Ir = 6.287e-5 kg m^2``, gear ratio 6. Their friction (``b q' + cf atan(100 q')``,
    ``b = 0.001``, ``cf = 0.16 / 0.12``) is not a physical parameter: it lives with these values
    in the model file ``configs/models/dfki_c1_model_1.0.yaml``, mapped to eq. (7)."""
    m = (0.5234602302310271, 0.6255677234174437)
    r = (0.2, 0.25569305436052964)
    i_joint = (0.031887199591513114, 0.05086984812807257)
    ir, gr = 6.287203962819607e-05, 6.0
    return PendubotParams(
        m1=m[0], m2=m[1], l1=0.2, lc1=r[0], lc2=r[1],
        I1=i_joint[0] - m[0] * r[0] ** 2, I2=i_joint[1] - m[1] * r[1] ** 2,
        g=9.81, l2=0.3, Ir1=ir, gr1=gr, Ir2=ir, gr2=gr,
    )


PRESETS: dict[str, PendubotParams] = {
    # Eom & Chwa (2015), section V-A. The paper does not give l2; 2 * lc2 is assumed for drawing.
    "eom2015": PendubotParams(m1=0.09, m2=0.73, l1=0.15, lc1=0.09, lc2=0.08, I1=0.0073, I2=0.0001, g=9.8),
    # RealAIGym's leaderboard plant (frictionless, no rotors)
    "dfki_c1": _dfki_c1(),
    # the identified hardware of the same design, rotors included
    "dfki_c1_hw": _dfki_c1_hw(),
}


def resolve_params(params: str | Mapping[str, Any] | PendubotParams | None) -> PendubotParams:
    """Turn a preset name, a mapping of the physical parameters or a ``PendubotParams`` into one.

    A mapping may name a preset under ``"preset"`` and override some of its fields.
    """
    if params is None:
        return PRESETS["eom2015"]
    if isinstance(params, PendubotParams):
        return params
    if isinstance(params, str):
        try:
            return PRESETS[params]
        except KeyError:
            raise ValueError(f"unknown params preset {params!r}; known: {sorted(PRESETS)}") from None
    if isinstance(params, Mapping):
        mapping = dict(params)
        if "preset" in mapping:
            base = resolve_params(str(mapping.pop("preset")))
            unknown = sorted((k for k in mapping if k not in PendubotParams.field_names()), key=repr)
            if unknown:
                raise ValueError(
                    f"params: unknown physical parameter(s) {unknown}; known: {list(PendubotParams.field_names())}"
                )
            return base.replace(**mapping)
        return PendubotParams.from_mapping(mapping)
    raise ValueError(f"params must be a preset name, a mapping or PendubotParams, got {type(params).__name__}")


def plant_problem(params: PendubotParams) -> str | None:
    """Why ``params`` is no plant the kernel integrates accurately, or ``None``: ``th1..th5``
    finite and > 0, ``th1 th2`` and ``th4 + th5`` finite, ``1 - th3^2 / (th1 th2)`` at least
    :data:`MIN_MASS_MATRIX_CONDITION`, and with rotors ``det M / (M11 M22)`` too at
    ``cos qu = +-1`` (its smallest values: the ratio is quasi-concave in ``cos qu``).

    """
    try:
        theta = [float(v) for v in params.theta]
    except OverflowError:  # float ** 2 beyond the range
        theta = [math.inf] * 5
    th1, th2, th3, th4, th5 = theta
    ok = (all(math.isfinite(v) and v > 0 for v in theta) and 0.0 < th1 * th2 < math.inf
          and math.isfinite(th4 + th5))
    ok = ok and 1.0 - th3 * th3 / (th1 * th2) >= MIN_MASS_MATRIX_CONDITION
    if not ok:
        return (f"the lumped parameters th1..th5 = {theta} are not a usable plant (each must be finite and > 0, "
                f"th1 th2 and th4 + th5 finite, 1 - th3^2 / (th1 th2) >= {MIN_MASS_MATRIX_CONDITION:g})")
    if params.Ir1 == 0.0 and params.Ir2 == 0.0:
        return None
    worst = mass_matrix_condition(params)
    if not worst >= MIN_MASS_MATRIX_CONDITION:
        return (f"the rotors (Ir1 = {params.Ir1!r}, gr1 = {params.gr1!r}, Ir2 = {params.Ir2!r}, gr2 = {params.gr2!r}) "
                f"make the mass matrix nearly singular: det M / (M11 M22) = {worst:.3g} < "
                f"{MIN_MASS_MATRIX_CONDITION:g}; the rotors' reflected inertias must not dwarf the links'")
    return None


def mass_matrix_condition(params: PendubotParams) -> float:
    """The smaller ``det M / (M11 M22)`` (in ``[0, 1]``) of the mass matrix, rotors included, at
    ``cos qu = +-1``; 0 when a term overflows.

    ``det M`` is computed without cancellation: the elbow rotor adds ``Ir2 v v^T`` (``v = (1, -gr2)``)
    to the matrix ``A`` of the links and the shoulder rotor, so ``det M = det A + Ir2 (gr2, 1) A (gr2, 1)^T``
    with ``det A = (th1 + gr1^2 Ir1) th2 - th3^2 cos^2 qu``.
    """
    th1, th2, th3 = (float(v) for v in params.theta[:3])
    shoulder, ir2, gr2 = params.gr1 * params.gr1 * params.Ir1, params.Ir2, params.gr2
    worst = math.inf
    for c in (-1.0, 1.0):
        a11, a12, a22 = th1 + th2 + 2.0 * th3 * c + shoulder, th2 + th3 * c, th2
        det = (th1 * th2 - th3 * th3 * c * c) + shoulder * th2 + ir2 * (gr2 * gr2 * a11 + 2.0 * gr2 * a12 + a22)
        m11, m22 = a11 + ir2, a22 + gr2 * gr2 * ir2
        scale = m11 * m22
        worst = min(worst, det / scale if 0.0 < scale < math.inf and math.isfinite(det) else 0.0)
    return worst
