"""Every kind of policy behind one interface and one spec grammar: reference variants, SB3 folders,
hybrids, controller folders."""
