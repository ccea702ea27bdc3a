"""Benchmarks that print numbers (never timed assertions): ``uav-tracker bench ...``."""
