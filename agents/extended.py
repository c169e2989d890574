"""The extended reference: the paper's controller carried over to friction on the passive joint.

Eom & Chwa compensate friction where the motor is. A real pendubot's elbow has friction too, and
the paper's controller fails there: its energy law cannot see what the elbow dissipates, its
observer's estimate does not enter the elbow's row, and a linear balance limit-cycles against a
Coulomb elbow. :class:`ExtendedReferencePolicy` keeps the paper's parts (the robust energy law
(18a)-(18b) with the hold prediction, the LQR, the switching region: a ``base_design`` of
the shipped ``reference.yaml``) and adds, per row and per control step (``docs/extended-reference.md`` has
the equations):

1. **Both rows observed** (:class:`agents.elbow_observer.JointObserver`): ``Omega_hat`` on the
   shoulder and the elbow rows, turned into disturbance torques ``(d_a, d_u) = M Omega_hat``; and
   the elbow's Coulomb level ``c_hat`` fitted online from the sliding samples
   (:class:`agents.elbow_observer.CoulombEstimator`).
2. **Swing-up that pumps what the elbow dissipates**: first (18a) with the paper's
   compensation, aiming at ``E_top + loss_gain pi c_hat`` (mode 0, ``energy``); once the total
   energy is within ``pumped_margin`` of ``E_top`` and the elbow can transmit torque
   (``c_hat >= c_min``), the rigid swing-up (mode 1, ``rigid``) that keeps link 2 aligned with
   link 1 by feedback, so that the elbow hardly slides (its loss is ``-d_u dqu``), and regulates
   link 2's energy (K2) of :mod:`agents.stuck_elbow`.
3. **Balance about the disturbance-shifted equilibrium**: with a sticking elbow, the stuck-elbow
   balance (mode 2, ``stuck``: link 2 brought to rest vertical, no torque across the elbow, never
   more than ``hold_fraction c_hat`` asked of it); otherwise the LQR about the equilibrium that
   the estimated ``d_u`` shifts (mode 3, ``free``, :class:`agents.shifted_balance.ShiftedBalancer`),
   which is the paper's LQR when the elbow is frictionless.

Supervisor per row: mode 0 -> 1 as above; 1 -> 2 when the elbow is at rest relative to link 1
(``|dqu| < v_stick``), ``|qu| < qu_max`` and the top is reachable with the clipped authority;
0 -> 3 in the paper's switching region (box and LQR level set); 2 -> swing-up when the elbow
slips (``|dqu| > v_slip``); 3 -> swing-up past the paper's fallback angles.

The policy reads only the env's nominal model (preset, torque limit, control period), like the
paper's: the friction is estimated, never read. ``predict`` has the project's interface.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.balance import balance_error
from agents.elbow_observer import N_SUMS, CoulombEstimator, JointObserver
from agents.model import NominalModel
from agents.policy import ControllerPolicy, as_policy
from agents.reference import ReferencePolicy, _deep_merge, load_reference_config
from agents.shifted_balance import ShiftedBalancer
from agents.stuck_elbow import StuckElbow
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.params import PRESETS

__all__ = ["ExtendedReferencePolicy", "EXTENDED_STATE_COLUMNS", "MODES"]

#: Mode numbers of the ``mode`` column.
MODES = {"energy": 0, "rigid": 1, "stuck": 2, "free": 3}

#: Columns of the per-row controller state returned by :meth:`ExtendedReferencePolicy.predict`.
EXTENDED_STATE_COLUMNS = (
    "started",  # 0 before the first step of an episode, 1 after
    "mode",  # see MODES
    "z_a",  # observer states (shoulder, elbow rows)
    "z_u",
    "dhat",  # adaptive bound of (18b)
    "qa",  # last angles (unwrapped step to step)
    "qu",
    "tau",  # last torque sent (N m)
    "time",  # time since the episode started (s)
    "pumped",  # 1 once E > E_top - pumped_margin
    "S00", "S01", "S11", "r0", "r1",  # least-squares sums of the Coulomb estimator
    "d_a",  # last disturbance torque estimates (N m), for logging
    "d_u",
    "c_hat",  # last Coulomb estimate of the elbow (N m; 0 until known)
    "first_balance_time",  # first time in a balancing mode (s), NaN before
    "balance_entries",  # number of entries into a balancing mode
    "exits",  # number of returns from balancing to swing-up
    "dqu_f",  # the elbow's speed low-passed for the stick/slip tests (rad/s)
)
_C = {name: i for i, name in enumerate(EXTENDED_STATE_COLUMNS)}
N_STATE = len(EXTENDED_STATE_COLUMNS)

_SECTIONS = {
    "base_design": None,
    "observer": ("L", "discretization"),
    "estimator": ("v_min", "n_min"),
    "energy": ("loss_gain", "pumped_margin"),
    "rigid": ("c_min", "U", "ke", "kq", "kdq"),
    "stuck": ("hold_fraction", "kp", "kd", "ke", "near", "margin", "v_stick", "v_slip", "qu_max", "v_filter"),
    "shifted": ("max_ratio",),
}


def _positive(section: str, key: str, value: Any) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"extended.{section}.{key} must be > 0, got {value!r}")
    return v


class ExtendedReferencePolicy(ControllerPolicy):
    """See the module docstring.

    Parameters
    ----------
    model: the nominal model (``NominalModel.from_env(env)``).
    design: a block under ``extended.designs`` of the configuration (default: its ``default_design``).
    config: a configuration mapping or YAML path (default the shipped ``reference.yaml``).
    overrides: a mapping deep-merged into the chosen block, e.g. ``{"stuck": {"kp": 30.0}}``.
    swing_up_policy: a policy (anything with SB3-style ``predict``) that replaces (18a) in the
        ``energy`` mode: the hybrid's hook, as in :class:`agents.reference.ReferencePolicy`. The
        supervisor, the observers, the rigid swing-up and both balances stay the extended ones.
    """

    state_size = N_STATE

    def __init__(self, model: NominalModel, design: str | None = None,
                 config: Mapping[str, Any] | str | Path | None = None,
                 overrides: Mapping[str, Any] | None = None, swing_up_policy: Any = None) -> None:
        raw = load_reference_config(config) if not isinstance(config, Mapping) else dict(config)
        ext = raw.get("extended") or {}
        designs = ext.get("designs") or {}
        design = design or ext.get("default_design")
        if design not in designs:
            raise ValueError(f"unknown extended reference design {design!r}; known: {sorted(designs)}")
        settings = _deep_merge(designs[design], overrides or {})
        unknown = sorted(set(settings) - set(_SECTIONS))
        if unknown:
            raise ValueError(f"unknown extended reference setting(s) {unknown}; known: {sorted(_SECTIONS)}")
        for section, keys in _SECTIONS.items():
            if keys is None:
                continue
            block = settings.get(section)
            if not isinstance(block, Mapping):
                raise ValueError(f"extended.{section} must be a mapping with keys {list(keys)}")
            bad = sorted(set(block) ^ set(keys))
            if bad:
                raise ValueError(f"extended.{section}: unknown or missing key(s) {bad}; expected {list(keys)}")
        self.design = design
        self.settings = settings
        self.model = model
        dt = model.control_dt

        # The paper's parts: (18a)-(18b) with its hold prediction, the LQR, the switching region.
        self.base = ReferencePolicy(model, use_observer=True, design=settings["base_design"], config=raw)
        obs = settings["observer"]
        self.observer = JointObserver(model, _positive("observer", "L", obs["L"]), str(obs["discretization"]))
        est = settings["estimator"]
        self.estimator = CoulombEstimator(_positive("estimator", "v_min", est["v_min"]), int(est["n_min"]))
        en = settings["energy"]
        self.loss_gain = float(en["loss_gain"])
        if not (math.isfinite(self.loss_gain) and self.loss_gain >= 0):
            raise ValueError(f"extended.energy.loss_gain must be >= 0, got {en['loss_gain']!r}")
        self.pumped_margin = _positive("energy", "pumped_margin", en["pumped_margin"])
        rg = settings["rigid"]
        st = settings["stuck"]
        self.c_min = _positive("rigid", "c_min", rg["c_min"])
        self.hold_fraction = _positive("stuck", "hold_fraction", st["hold_fraction"])
        if self.hold_fraction >= 1.0:
            raise ValueError(f"extended.stuck.hold_fraction must be < 1 (below the elbow's level), "
                             f"got {st['hold_fraction']!r}")
        self.v_stick = _positive("stuck", "v_stick", st["v_stick"])
        self.v_slip = _positive("stuck", "v_slip", st["v_slip"])
        if self.v_slip <= self.v_stick:
            raise ValueError("extended.stuck.v_slip must exceed v_stick (hysteresis)")
        self.qu_max = _positive("stuck", "qu_max", st["qu_max"])
        # first-order low-pass of dqu for the stick/slip tests: weight of the new sample per step
        tf = float(st["v_filter"])
        if not (math.isfinite(tf) and tf >= 0):
            raise ValueError(f"extended.stuck.v_filter must be >= 0 (s), got {st['v_filter']!r}")
        self.v_alpha = 1.0 if tf == 0 else -math.expm1(-dt / tf)
        self.stuck = StuckElbow(
            model, U=float(rg["U"]), ke=float(rg["ke"]), kq=float(rg["kq"]), kdq=float(rg["kdq"]),
            kp=float(st["kp"]), kd=float(st["kd"]), ke_stuck=float(st["ke"]), near=float(st["near"]),
            margin=float(st["margin"]),
        )
        self.shifted = ShiftedBalancer(self.base.balancer, float(settings["shifted"]["max_ratio"]))
        self.lead = self.base.swing_up_lead * dt
        self.swing_up_policy = None if swing_up_policy is None else as_policy(swing_up_policy)
        self._state: np.ndarray | None = None

    @classmethod
    def from_env(cls, env: Any, design: str | None = None, **kwargs: Any) -> ExtendedReferencePolicy:
        """Build from the env's nominal model (configured preset, torque limit, control period).

        Without ``design``, the block named after the env's preset (``dfki_c1``); a plant with no
        block of its own raises ``ValueError`` (the gains are plant-specific)."""
        config = env.unwrapped.config
        if design is None:
            names = [name for name, p in PRESETS.items() if p == config.params]
            raw = kwargs.get("config")
            raw = load_reference_config(raw) if not isinstance(raw, Mapping) else dict(raw)
            known = sorted((raw.get("extended") or {}).get("designs") or {})
            matches = [name for name in names if name in known]
            if not matches:
                raise ValueError(
                    f"no extended reference design for this plant (preset {names[0] if names else 'custom'!r}); "
                    f"known designs: {known}; pass design= (policy spec reference:extended@<design>) to use one anyway"
                )
            design = matches[0]
        return cls(NominalModel.from_env(env), design=design, **kwargs)

    # -- Policy interface ---------------------------------------------------------------------

    def initial_state(self, n: int) -> np.ndarray:
        st = np.zeros((n, N_STATE))
        st[:, _C["first_balance_time"]] = np.nan
        return st

    @staticmethod
    def column(name: str) -> int:
        """Index of a named column of the controller state (see :data:`EXTENDED_STATE_COLUMNS`)."""
        return _C[name]

    # -- the controller -------------------------------------------------------------------------

    def _step(self, obs: np.ndarray, st: np.ndarray) -> np.ndarray:
        """One control step for every row; updates ``st`` in place; returns the torque (N m)."""
        dt = self.model.control_dt
        lim = self.model.torque_limit
        n = obs.shape[0]
        init = st[:, _C["started"]] == 0.0
        qa_w = np.arctan2(obs[:, 1], obs[:, 0])
        qu_w = np.arctan2(obs[:, 3], obs[:, 2])
        x = np.empty((n, 4))
        x[:, 0] = np.where(init, qa_w, st[:, _C["qa"]] + wrap(qa_w - st[:, _C["qa"]]))
        x[:, 1] = np.where(init, qu_w, st[:, _C["qu"]] + wrap(qu_w - st[:, _C["qu"]]))
        x[:, 2:] = obs[:, 4:6]
        terms = self.model.terms(x)

        z = np.where(init[:, None], self.observer.initial_z(x[:, 2:]), st[:, [_C["z_a"], _C["z_u"]]])
        dhat = np.where(init, self.base.swing_up.initial_dhat, st[:, _C["dhat"]])
        mode = np.where(init, 0.0, st[:, _C["mode"]])
        t = np.where(init, 0.0, st[:, _C["time"]])
        sums = np.where(init[:, None], 0.0, st[:, _C["S00"]:_C["r1"] + 1])
        dqu_f = x[:, 3] if self.v_alpha == 1.0 else np.where(
            init, x[:, 3], st[:, _C["dqu_f"]] + self.v_alpha * (x[:, 3] - st[:, _C["dqu_f"]]))
        omega = self.observer.estimate(z, x[:, 2:])
        d_a, d_u = self.observer.torques(omega, terms)
        sums = self.estimator.update(sums, x[:, 3], d_u)
        c_hat, _, known = self.estimator.estimate(sums)
        c_hold = self.hold_fraction * c_hat
        energy = self.model.energy(x)
        pumped = np.where(init, 0.0, st[:, _C["pumped"]]) > 0.0
        pumped |= energy - self.model.e_top > -self.pumped_margin
        # The rigid swing-up needs an elbow that transmits torque, known from its sliding samples
        # (the first energy pump provides them); otherwise the paper's path.
        rigid = pumped & known & (c_hat >= self.c_min)

        # -- supervisor ---------------------------------------------------------------------------
        link2 = self.stuck.state(x, terms)
        e = balance_error(x)
        swinging = mode < MODES["stuck"]
        to_stuck = (swinging & rigid & (np.abs(dqu_f) < self.v_stick) & (np.abs(link2.qu) < self.qu_max)
                    & self.stuck.reachable(link2, c_hold))
        to_free = swinging & ~rigid & np.all(np.abs(e) <= self.base.region, axis=1)
        if self.base.lyapunov_level is not None and to_free.any():
            rows = np.flatnonzero(to_free)
            to_free[rows] = self.base.balancer.lyapunov(e[rows]) <= self.base.lyapunov_level
        slipped = (mode == MODES["stuck"]) & (np.abs(dqu_f) > self.v_slip)
        fell = np.zeros(n, dtype=bool)
        if self.base.fallback is not None:
            fell = (mode == MODES["free"]) & ((np.abs(e[:, 0]) > self.base.fallback[0])
                                              | (np.abs(e[:, 1]) > self.base.fallback[1]))
        exits = slipped | fell
        new_mode = np.where(rigid, float(MODES["rigid"]), float(MODES["energy"]))
        keep = ~swinging & ~exits
        new_mode = np.where(keep, mode, new_mode)
        new_mode = np.where(to_stuck, float(MODES["stuck"]), np.where(to_free, float(MODES["free"]), new_mode))
        entries = to_stuck | to_free

        # -- torque per mode (each law works row by row) --------------------------------------------
        tau = np.zeros(n)
        rows = np.flatnonzero(new_mode == MODES["energy"])
        if rows.size and self.swing_up_policy is not None:
            learned, _ = self.swing_up_policy.predict(obs, deterministic=True)
            learned = np.clip(np.asarray(learned, dtype=np.float64).reshape(-1), -1.0, 1.0) * lim
            tau[rows] = learned[rows]
        elif rows.size:
            offset = self.loss_gain * math.pi * c_hat[rows]
            tau[rows] = self.base.swing_up.sampled_torque(x[rows], dhat[rows], omega[rows, 0], self.lead, offset)
        rows = np.flatnonzero(new_mode == MODES["rigid"])
        if rows.size:
            tau[rows] = self.stuck.rigid_torque(x[rows], _take(link2, rows), d_a[rows], d_u[rows])
        rows = np.flatnonzero(new_mode == MODES["stuck"])
        if rows.size:
            tau[rows] = self.stuck.stuck_torque(_take(link2, rows), d_a[rows], c_hold[rows])
        rows = np.flatnonzero(new_mode == MODES["free"])
        if rows.size:
            tau[rows] = self.shifted.torque(x[rows], d_a[rows], d_u[rows])
        tau = np.clip(np.nan_to_num(tau, nan=0.0, posinf=lim, neginf=-lim), -lim, lim)
        # The torque the env will apply: the float32 action times the limit.
        tau = (tau / lim).astype(np.float32).astype(np.float64) * lim

        in_energy = new_mode == MODES["energy"]
        dhat = np.where(in_energy, self.base.swing_up.adapt(dhat, x[:, 2], dt), dhat)
        z = self.observer.update(z, x[:, 2:], terms, tau)

        st[:, _C["started"]] = 1.0
        st[:, _C["mode"]] = new_mode
        st[:, _C["z_a"]] = z[:, 0]
        st[:, _C["z_u"]] = z[:, 1]
        st[:, _C["dhat"]] = dhat
        st[:, _C["qa"]] = x[:, 0]
        st[:, _C["qu"]] = x[:, 1]
        st[:, _C["tau"]] = tau
        st[:, _C["pumped"]] = pumped
        st[:, _C["S00"]:_C["r1"] + 1] = sums
        st[:, _C["d_a"]] = d_a
        st[:, _C["d_u"]] = d_u
        st[:, _C["c_hat"]] = c_hat
        first = np.where(init, np.nan, st[:, _C["first_balance_time"]])
        st[:, _C["first_balance_time"]] = np.where(entries & np.isnan(first), t, first)
        st[:, _C["balance_entries"]] = np.where(init, 0.0, st[:, _C["balance_entries"]]) + entries
        st[:, _C["exits"]] = np.where(init, 0.0, st[:, _C["exits"]]) + exits
        st[:, _C["dqu_f"]] = dqu_f
        st[:, _C["time"]] = t + dt
        return tau

    def describe(self) -> dict[str, Any]:
        """What the controller knows and uses (for reports and tests)."""
        return {
            "design": self.design,
            "base_design": self.base.design,
            "theta": self.model.theta.tolist(),
            "torque_limit": self.model.torque_limit,
            "control_dt": self.model.control_dt,
            "K": self.base.balancer.K.tolist(),
            "settings": {k: dict(v) if isinstance(v, Mapping) else v for k, v in self.settings.items()},
        }


def _take(s: Any, rows: np.ndarray) -> Any:
    """The rows ``rows`` of a :class:`agents.stuck_elbow.Link2State`."""
    return type(s)(**{k: v[rows] for k, v in vars(s).items()})


assert N_SUMS == _C["r1"] - _C["S00"] + 1
