"""Controllers for the pendubot envs: the paper's reference policy and its parts.

``ReferencePolicy.from_env(env)`` builds the robust energy swing-up (18), the switching supervisor
and the observer-based LQR (40) from the env's nominal model; every policy of the project offers
``reset()`` and SB3-style ``predict`` (see :mod:`agents.policy`).
"""

from agents.model import NominalModel
from agents.policy import Policy, SB3Policy, as_policy
from agents.reference import ReferencePolicy

__all__ = ["ReferencePolicy", "NominalModel", "Policy", "SB3Policy", "as_policy"]
