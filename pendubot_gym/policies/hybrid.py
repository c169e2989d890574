"""A learned swing-up handing over to the reference observer-based balancing.

:class:`HybridPolicy` is the paper's controller (:class:`agents.reference.ReferencePolicy`) with
its energy swing-up law replaced by a learned policy through the reference's public
``swing_up_policy`` hook: the *same* supervisor decides the mode per row (swing-up until the
state enters the switching region ``(0.35, 0.4, 0.3, 0.3)``, then observer-based LQR (40), back
to swing-up past the fallback angles), and the disturbance observer is fed the torque actually
sent in both modes, so it has converged at the switch. The learner's only job is to bring the arm
into the switching region; the balancing is the reference's, so it inherits the observer's
robustness to the friction at the top.

``predict`` has the project's interface (``agents.policy``): one observation or a batch, the
reference's per-row state in and out, ``episode_start`` resets rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.model import NominalModel
from agents.reference import ReferencePolicy

__all__ = ["HybridPolicy"]


class HybridPolicy(ReferencePolicy):
    """Learned swing-up (any policy with SB3-style ``predict``) + the reference's supervisor,
    observer and balancing. ``reference_kwargs`` go to :class:`ReferencePolicy`."""

    def __init__(self, learner: Any, model: NominalModel, **reference_kwargs: Any) -> None:
        super().__init__(model, swing_up_policy=learner, **reference_kwargs)

    @property
    def learner(self):
        return self.swing_up_policy

    @classmethod
    def from_env(cls, learner: Any, env: Any, **reference_kwargs: Any) -> HybridPolicy:  # type: ignore[override]
        """Reference part from the env's nominal description (as ``ReferencePolicy.from_env``)."""
        return cls(learner, NominalModel.from_env(env), **reference_kwargs)

    def mode(self, state: np.ndarray) -> np.ndarray:
        """Per row: 0 learned swing-up, 1 reference balancing (from the state ``predict`` returned)."""
        return np.asarray(state)[:, ReferencePolicy.column("mode")]
