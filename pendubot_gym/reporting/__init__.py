"""Reports of the benchmarks and studies: shared table and figure helpers, one module per report."""
