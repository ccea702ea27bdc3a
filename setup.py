"""The package list, which pyproject.toml cannot hold next to a mapped folder.

``[tool.setuptools.packages.find]`` finds only folders under the packages' own directories, and the models
live in the top-level ``models/`` folder (``[tool.setuptools.package-dir]`` maps it to ``uav_tracker._models``,
package data ``*.onnx``). So: every package ``find_packages`` finds, plus that one. Everything else is in
``pyproject.toml``.
"""

from setuptools import find_packages, setup

setup(packages=[*find_packages(include=["uav_tracker*", "sitl*", "uav_lab*"]), "uav_tracker._models"])
