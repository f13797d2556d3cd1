"""Benchmarks: ``python -m benchmarks`` (or ``make bench``). Ratios are measured side by side in one run."""
