"""Benchmarks and accuracy figures of sim/ (each quoted in docs/sim.md with its command)."""
