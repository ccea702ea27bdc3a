"""C3Net training: on-the-fly window sampling, augmentation, the training loop and evaluation."""
