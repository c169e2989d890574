"""Benchmarks of policies: the comparison protocol, the elbow-friction study, the paper's experiments
and RealAIGym's protocols."""
