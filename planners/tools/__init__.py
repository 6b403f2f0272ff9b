"""Runnable measurements, outside the library: the benchmark and the surveys (python -m ...)."""
