"""Benchmarks of policies and of the package: the comparison protocol and its run, the
elbow-friction study, the paper's experiments, RealAIGym's protocols, one policy's evaluation over
seeded episodes, the envs' speed and the start-up cost."""
