"""Every kind of policy behind one interface and one spec grammar: reference variants, SB3 folders,
hybrids, controller folders.

``grammar`` parses a spec (:func:`~pendubot_gym.policies.grammar.parse_spec`), ``search`` finds the
folder it names (``PENDUBOT_MODELS``, ``./models``), ``spec`` builds it
(:func:`~pendubot_gym.policies.spec.load_policy`)."""
