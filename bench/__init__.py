"""Benchmarks (`make bench`): measured and reported, never asserted against the wall clock."""
