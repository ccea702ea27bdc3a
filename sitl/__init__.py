"""Simulator for uav-tracker: scenes, a virtual pan/tilt camera, ground truth, metrics, and a MAVLink SITL."""
