"""The paper's reference policy: robust energy swing-up, switching supervisor, observer-based LQR.

Per control step and per row (all rows at once, numpy only):

1. Angles from the observation by ``atan2`` (the observation's cos/sin); velocities from the
   observation, or, with ``measured_angles=True``, from the angles through the paper's derivative
   filter (50) (:class:`pendubot_gym.envs.realism.DerivativeFilter`, on angles unwrapped step to step).
2. The nominal model's ``Fa, Ga`` and energy (:mod:`agents.model`, i.e. the kernel with the
   nominal parameters and no friction) and the observer's estimate ``Omega_a_hat``.
3. Supervisor (section V-B): swing-up until the state enters the switching region
   ``|qa - pi/2| <= 0.35, |qu| <= 0.4, |dqa| <= 0.3, |dqu| <= 0.3`` (configurable) and, when
   ``lyapunov_level`` is set, ``e^T P e <= level`` (``P`` the LQR's Riccati solution, so that the
   saturated LQR can catch the arm), then balancing; optionally back to swing-up when the angles
   leave a fallback region.
4. Torque: (18a) in swing-up; ``-K e`` (36), or ``-K e - Omega_a_hat / Ga`` (40) with the observer,
   in balancing; saturated at the env's torque limit. The observer is updated with the torque
   actually sent and runs in both modes, so it has converged at the switch. ``Dhat`` adapts (18b)
   during swing-up.

The policy is built from the env's *nominal* description only (preset, torque limit, control
period): :meth:`ReferencePolicy.from_env` never reads the friction or the per-episode draw.
Gains come from the shipped ``reference.yaml`` (package data, :mod:`pendubot_gym.data`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.balance import LQRBalancer, balance_error
from agents.model import NominalModel
from agents.observer import DisturbanceObserver
from agents.policy import ControllerPolicy, as_policy
from agents.swing_up import EnergySwingUp
from pendubot_gym.data import reference_config
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.envs.realism import DerivativeFilter

__all__ = ["ReferencePolicy", "load_reference_config", "DEFAULT_CONFIG_PATH", "STATE_COLUMNS"]

#: The shipped configuration (package data, :func:`pendubot_gym.data.reference_config`).
DEFAULT_CONFIG_PATH = reference_config()

#: Columns of the per-row controller state returned by :meth:`ReferencePolicy.predict`.
STATE_COLUMNS = (
    "started",  # 0 before the first step of an episode, 1 after
    "mode",  # 0 swing-up, 1 balancing
    "z",  # observer state
    "dhat",  # adaptive bound of (18b)
    "qa",  # last angle (unwrapped step to step)
    "qu",
    "omega_hat",  # last disturbance estimate (rad/s^2), for logging
    "tau",  # last torque sent (N m)
    "time",  # time since the episode started (s)
    "switch_time",  # time of the last switch to balancing (s), NaN before
    "first_switch_time",  # time of the first switch to balancing (s), NaN before
    "switches",  # number of switches to balancing
    "fallbacks",  # number of returns from balancing to swing-up
    "filter_a0",  # derivative-filter state (measured_angles), qa then qu
    "filter_a1",
    "filter_u0",
    "filter_u1",
)
_C = {name: i for i, name in enumerate(STATE_COLUMNS)}
N_STATE = len(STATE_COLUMNS)


def _deep_merge(base: dict, changes: Mapping) -> dict:
    out = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_reference_config(path: str | Path | None = None) -> dict:
    """The YAML configuration of the reference policy (default: the shipped one, :data:`DEFAULT_CONFIG_PATH`)."""
    path = DEFAULT_CONFIG_PATH if path is None else Path(path)
    if not path.exists():
        raise FileNotFoundError(f"reference-policy configuration not found: {path}")
    with open(path) as fh:
        return yaml.safe_load(fh)


class ReferencePolicy(ControllerPolicy):
    """Swing-up (18) + switching + LQR / observer-based LQR (36)-(40); see the module docstring.

    Parameters
    ----------
    model: the nominal model (``NominalModel.from_env(env)``).
    use_observer: balance with (40) instead of (36).
    robust_swing_up: (18a)-(18b) with the adaptive term; ``False`` is the plain law of [11].
    measured_angles: ignore the observed velocities; estimate them from the angles by (50).
    design: name of a block under ``designs`` in the configuration (default: its ``default_design``).
    config: a configuration mapping or YAML path (default: the shipped one, :data:`DEFAULT_CONFIG_PATH`).
    overrides: a mapping deep-merged into the chosen design block and top-level settings, e.g.
        ``{"swing_up": {"KP": 2.0}, "supervisor": {"fallback": None}}``.
    """

    state_size = N_STATE

    def __init__(
        self,
        model: NominalModel,
        use_observer: bool = True,
        robust_swing_up: bool = True,
        measured_angles: bool = False,
        design: str | None = None,
        config: Mapping[str, Any] | str | Path | None = None,
        overrides: Mapping[str, Any] | None = None,
        swing_up_policy: Any = None,
    ) -> None:
        raw = load_reference_config(config) if not isinstance(config, Mapping) else dict(config)
        design = design or raw.get("default_design", "continuous")
        if design not in raw.get("designs", {}):
            raise ValueError(f"unknown reference design {design!r}; known: {sorted(raw.get('designs', {}))}")
        # Top-level settings (supervisor, velocity_filter) first, then the design block on top of
        # them, so a design may carry its own, e.g. a plant-specific supervisor.
        settings = _deep_merge({k: v for k, v in raw.items() if k not in ("designs",)}, raw["designs"][design])
        settings = _deep_merge(settings, overrides or {})
        self.design = design
        self.settings = settings
        self.model = model
        self.use_observer = bool(use_observer)
        self.robust_swing_up = bool(robust_swing_up)
        self.measured_angles = bool(measured_angles)
        dt = model.control_dt

        sw = dict(settings["swing_up"])
        try:
            self.swing_up = EnergySwingUp(model, robust=self.robust_swing_up, **{k: float(v) for k, v in sw.items()})
        except ValueError as exc:  # the usual cause: a design tuned for another plant
            raise ValueError(f"reference design {design!r} does not suit this plant: {exc}; choose another with "
                             f"design= (policy spec reference@<design>), known: {sorted(raw['designs'])}") from exc
        bal = dict(settings["balance"])
        self.balancer = LQRBalancer(
            model, Q=tuple(float(q) for q in bal["Q"]), R=float(bal["R"]), discrete=bool(bal.get("discrete", False))
        )
        obs_cfg = dict(settings["observer"])
        self.observer = DisturbanceObserver(float(obs_cfg["L"]), dt, str(obs_cfg.get("discretization", "euler")))
        self.compensate_swing_up = bool(obs_cfg.get("compensate_swing_up", False))
        self.swing_up_lead = float(settings.get("swing_up_lead", 0.0))
        sup = dict(settings["supervisor"])
        self.region = np.asarray(sup["region"], dtype=np.float64)
        if self.region.shape != (4,) or np.any(self.region <= 0):
            raise ValueError(f"supervisor.region must be 4 positive half-widths, got {sup['region']!r}")
        level = sup.get("lyapunov_level")
        self.lyapunov_level = None if level is None else float(level)
        fb = sup.get("fallback")
        self.fallback = None if fb is None else np.asarray(fb, dtype=np.float64)
        if self.fallback is not None and self.fallback.shape != (2,):
            raise ValueError(f"supervisor.fallback must be None or (|qa - pi/2|, |qu|) limits, got {fb!r}")
        vf = dict(settings.get("velocity_filter", {}))
        self.velocity_filter = DerivativeFilter(dt=dt, **{k: float(v) for k, v in vf.items()})
        # A policy (anything with SB3-style predict) that replaces the energy law in swing-up mode:
        # the hybrid's hook. Supervisor, observer and balancing stay the reference's.
        self.swing_up_policy = None if swing_up_policy is None else as_policy(swing_up_policy)
        self._state: np.ndarray | None = None

    @classmethod
    def from_env(cls, env: Any, use_observer: bool = True, robust_swing_up: bool = True, **kwargs: Any
                 ) -> ReferencePolicy:
        """Build from the env's nominal model: configured preset, torque limit and control period."""
        return cls(NominalModel.from_env(env), use_observer=use_observer, robust_swing_up=robust_swing_up, **kwargs)

    # -- Policy interface ---------------------------------------------------------------------

    def initial_state(self, n: int) -> np.ndarray:
        """A fresh state for ``n`` rows (initialised at their first observation)."""
        st = np.zeros((n, N_STATE))
        st[:, _C["switch_time"]] = np.nan
        st[:, _C["first_switch_time"]] = np.nan
        return st

    # -- the controller -------------------------------------------------------------------------

    @staticmethod
    def column(name: str) -> int:
        """Index of a named column of the controller state (see :data:`STATE_COLUMNS`)."""
        return _C[name]

    def _step(self, obs: np.ndarray, st: np.ndarray) -> np.ndarray:
        """One control step for every row; updates ``st`` in place; returns the torque (N m)."""
        dt = self.model.control_dt
        init = st[:, _C["started"]] == 0.0
        qa_w = np.arctan2(obs[:, 1], obs[:, 0])
        qu_w = np.arctan2(obs[:, 3], obs[:, 2])
        qa = np.where(init, qa_w, st[:, _C["qa"]] + wrap(qa_w - st[:, _C["qa"]]))
        qu = np.where(init, qu_w, st[:, _C["qu"]] + wrap(qu_w - st[:, _C["qu"]]))
        x = np.empty((obs.shape[0], 4))
        x[:, 0] = qa
        x[:, 1] = qu
        if self.measured_angles:
            angles = x[:, :2].copy()
            fz = st[:, _C["filter_a0"]:_C["filter_u1"] + 1].reshape(-1, 2, 2).copy()
            if np.any(init):
                fz[init] = self.velocity_filter.rest_state(angles[init])
            x[:, 2:] = self.velocity_filter.step(fz, angles)
            st[:, _C["filter_a0"]:_C["filter_u1"] + 1] = fz.reshape(-1, 4)
        else:
            x[:, 2:] = obs[:, 4:6]
        dqa = x[:, 2]
        terms = self.model.terms(x)
        fa, ga = terms[:, 0], terms[:, 1]

        z = np.where(init, self.observer.initial_z(dqa), st[:, _C["z"]])
        dhat = np.where(init, self.swing_up.initial_dhat, st[:, _C["dhat"]])
        mode = np.where(init, 0.0, st[:, _C["mode"]])
        t = np.where(init, 0.0, st[:, _C["time"]])
        omega_hat = self.observer.estimate(z, dqa)

        e = balance_error(x)
        switch = (mode == 0.0) & np.all(np.abs(e) <= self.region, axis=1)
        if self.lyapunov_level is not None and switch.any():
            # only the rows that would switch need the level test (row by row, so a subset
            # gives the same numbers as the whole batch)
            cand = np.flatnonzero(switch)
            switch[cand] = self.balancer.lyapunov(e[cand]) <= self.lyapunov_level
        new_mode = np.where(switch, 1.0, mode)
        fell = np.zeros(obs.shape[0], dtype=bool)
        if self.fallback is not None:
            fell = (new_mode == 1.0) & ((np.abs(e[:, 0]) > self.fallback[0]) | (np.abs(e[:, 1]) > self.fallback[1]))
            new_mode = np.where(fell, 0.0, new_mode)
        balancing = new_mode == 1.0

        k = self.balancer.K
        tau_bal = -(e[:, 0] * k[0] + e[:, 1] * k[1] + e[:, 2] * k[2] + e[:, 3] * k[3])
        if self.use_observer:
            tau_bal = tau_bal - omega_hat / ga
        if np.all(balancing):
            tau = tau_bal
        else:
            if self.swing_up_policy is not None:
                learned, _ = self.swing_up_policy.predict(obs, deterministic=True)
                tau_sw = np.clip(np.asarray(learned, dtype=np.float64).reshape(-1), -1.0, 1.0) * self.model.torque_limit
                tau = np.where(balancing, tau_bal, tau_sw)
            else:
                # the law of (18) on the rows still swinging only (it works row by row)
                rows = np.flatnonzero(~balancing)
                tau = tau_bal.copy()
                tau[rows] = self.swing_up.sampled_torque(
                    x[rows], dhat[rows], omega_hat[rows] if self.compensate_swing_up else None,
                    self.swing_up_lead * dt,
                )
        lim = self.model.torque_limit
        tau = np.clip(np.nan_to_num(tau, nan=0.0, posinf=lim, neginf=-lim), -lim, lim)
        # The torque the env will apply: the float32 action times the limit.
        tau = (tau / lim).astype(np.float32).astype(np.float64) * lim

        dhat = np.where(balancing, dhat, self.swing_up.adapt(dhat, dqa, dt))
        z = self.observer.update(z, dqa, fa, ga, tau)

        st[:, _C["started"]] = 1.0
        st[:, _C["mode"]] = new_mode
        st[:, _C["z"]] = z
        st[:, _C["dhat"]] = dhat
        st[:, _C["qa"]] = qa
        st[:, _C["qu"]] = qu
        st[:, _C["omega_hat"]] = omega_hat
        st[:, _C["tau"]] = tau
        st[:, _C["switch_time"]] = np.where(switch, t, np.where(init, np.nan, st[:, _C["switch_time"]]))
        first = st[:, _C["first_switch_time"]]
        st[:, _C["first_switch_time"]] = np.where(switch & (init | np.isnan(first)), t, np.where(init, np.nan, first))
        st[:, _C["switches"]] = np.where(init, 0.0, st[:, _C["switches"]]) + switch
        st[:, _C["fallbacks"]] = np.where(init, 0.0, st[:, _C["fallbacks"]]) + fell
        st[:, _C["time"]] = t + dt
        return tau

    # -- introspection ---------------------------------------------------------------------------

    def describe(self) -> dict[str, Any]:
        """What the controller knows and uses (for reports and tests)."""
        return {
            "design": self.design,
            "theta": self.model.theta.tolist(),
            "torque_limit": self.model.torque_limit,
            "control_dt": self.model.control_dt,
            "use_observer": self.use_observer,
            "robust_swing_up": self.robust_swing_up,
            "measured_angles": self.measured_angles,
            "K": self.balancer.K.tolist(),
            "swing_up": {k: getattr(self.swing_up, k) for k in ("KE", "KD", "KP", "dw", "delta", "Dhat0", "Dhat_max")},
            "observer": {"L": self.observer.gain, "beta": self.observer.beta,
                         "discretization": self.observer.discretization},
            "region": self.region.tolist(),
            "fallback": None if self.fallback is None else self.fallback.tolist(),
        }

