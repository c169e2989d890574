"""The physics: parameters, friction laws, the compiled kernel, model files and the one angle wrap."""
