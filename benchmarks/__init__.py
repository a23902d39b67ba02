"""Benchmarks: run each as ``python -m benchmarks.bench_<name>`` from the repository root, all by ``make bench``."""
