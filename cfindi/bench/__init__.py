"""Benchmarks run by `cfindi bench` (one module per benchmark, each with ``run(args) -> dict``)."""
