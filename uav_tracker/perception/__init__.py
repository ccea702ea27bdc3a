"""Onboard perception baselines: detect people, track them, steer to the tracks' centroid.

The paper compares C3Net (one network, frame -> displacement) with detector + tracker pipelines.
This package holds those pipelines behind the same :class:`uav_tracker.steering.SteeringMethod`
seam, so the controller, the replay and the evaluation run them exactly like C3Net:

* :mod:`.detection` -- the :class:`Detector` seam and the :class:`Detections` value object;
* :mod:`.hog` -- OpenCV's SVM-HOG people detector, multi-scale, with NMS;
* :mod:`.yolo` -- YOLOv3-tiny COCO (class person) on OpenCV DNN;
* :mod:`.sort` -- the SORT tracker (Kalman filter per box, IoU + linear assignment, birth/death);
* :mod:`.steering` -- :class:`DetectorSteering`, detector + SORT as a steering method;
* :mod:`.methods` -- the methods by name (``hog``, ``tinyyolo``; PDN's place is described there).

Nothing here imports torch or the simulator.
"""

from uav_tracker.perception.detection import Detections, Detector
from uav_tracker.perception.methods import DETECTOR_METHODS, DetectorMethodConfig, build_detector, detector_steering
from uav_tracker.perception.sort import SortConfig, SortTracker, Track
from uav_tracker.perception.steering import DetectorSteering

__all__ = [
    "DETECTOR_METHODS",
    "Detections",
    "Detector",
    "DetectorMethodConfig",
    "DetectorSteering",
    "SortConfig",
    "SortTracker",
    "Track",
    "build_detector",
    "detector_steering",
]
