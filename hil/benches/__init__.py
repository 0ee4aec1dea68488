"""Benchmark implementations behind ``hil bench``."""
