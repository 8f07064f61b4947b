"""Benchmarks run by ``python -m anglenav_ros bench <name>``."""
