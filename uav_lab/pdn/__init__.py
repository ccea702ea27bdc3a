"""PDN, the paper's pedestrian detection network baseline: a small anchor-free detector trained here.

* :mod:`.network` -- the torch network (a feature extractor slightly larger than C3Net's, a
  CenterNet-style head at stride 8: person-centre heatmap, box size, sub-cell offset);
* :mod:`.targets` -- ground-truth boxes -> heatmap / size / offset training targets, and the loss;
* :mod:`.train` -- the training loop on the same windows and split as C3Net (``uav-tracker train-pdn``);
* :mod:`.average_precision` -- COCO AP of any :class:`uav_tracker.perception.detection.Detector` on
  labelled windows (pycocotools).

Inference onboard needs none of this: ``models/pdn.onnx`` runs through onnxruntime in
:mod:`uav_tracker.perception.pdn`.
"""
