"""The detector + tracker method names, importable without OpenCV, scipy or onnxruntime (CLI choices)."""

DETECTOR_METHODS = ("hog", "tinyyolo", "pdn")
"""Steering methods made of a detector and SORT (built by :mod:`uav_tracker.perception.methods`)."""
