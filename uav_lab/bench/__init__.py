"""Benchmarks that need the simulator (registered under ``uav-tracker bench``)."""
