"""C3Net: the network, its preprocessing, checkpoints, export, predictors and explanations.

Only the torch-facing modules (``network``, ``checkpoint``, ``export``, ``explain``) import torch;
``preprocess`` and the ONNX predictor need only numpy, OpenCV and onnxruntime.
"""
