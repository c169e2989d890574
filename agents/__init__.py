"""Controllers for the pendubot envs (the paper's reference policy and its parts)."""
