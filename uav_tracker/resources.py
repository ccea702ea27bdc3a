"""Files that ship with the package (the C3Net and PDN models) and files that only a source checkout has.

The models live in the repository's top-level ``models/`` folder, the one source of truth. The build maps
that folder into the package as ``uav_tracker._models`` (``[tool.setuptools.package-dir]`` in
``pyproject.toml``, ``*.onnx`` as package data), so a wheel or a ``pip install .`` carries
``uav_tracker/_models/c3net.onnx`` and ``pdn.onnx``, found here through :mod:`importlib.resources`.

An editable install (``pip install -e .``) and a plain checkout on ``PYTHONPATH`` have no such package:
setuptools' editable finder cannot map a namespace package nested in a regular one, and ``models/`` has no
``__init__.py``. There :func:`shipped_model` reads the checkout's ``models/`` folder directly, which is the
same file. Anything else only a checkout has (``models/c3net.pt``, ``../shared/models``,
``../shared/data``) is found with :func:`checkout_root`, which is None in an installed package, so the
caller can say so instead of pointing at a path inside ``site-packages``.
"""

from __future__ import annotations

import importlib.resources
import importlib.util
from pathlib import Path

import uav_tracker
from uav_tracker.errors import ConfigError

MODELS_PACKAGE = "uav_tracker._models"
"""The package the build maps ``models/`` to."""
SHIPPED_MODELS = ("c3net.onnx", "pdn.onnx")
"""What the wheel carries (``package-data``)."""
_SOURCE_ROOT = Path(uav_tracker.__file__).resolve().parents[1]
"""The folder above the package: a checkout's root, or ``site-packages`` when installed."""


def checkout_root() -> Path | None:
    """The source checkout this package is imported from (the folder with ``pyproject.toml``), or None.

    None for an installed package (wheel, ``pip install .``): nothing beside ``site-packages`` belongs to it.
    """
    root = _SOURCE_ROOT
    return root if (root / "pyproject.toml").is_file() and (root / "models").is_dir() else None


def packaged_models_dir() -> Path | None:
    """The installed ``uav_tracker/_models`` folder (wheel or ``pip install .``), or None in a checkout."""
    if importlib.util.find_spec(MODELS_PACKAGE) is None:
        return None
    # A namespace package (no __init__.py): files() is a MultiplexedPath; a file in it is a plain Path.
    anchor = importlib.resources.files(MODELS_PACKAGE).joinpath(SHIPPED_MODELS[0])
    return anchor.parent if isinstance(anchor, Path) and anchor.is_file() else None


def models_dir() -> Path:
    """Where the shipped models are: the package's data, else the checkout's ``models/``.

    Never raises: without either, the path a checkout would have (the file checks name it).
    """
    packaged = packaged_models_dir()
    if packaged is not None:
        return packaged
    return _SOURCE_ROOT / "models"


def shipped_model(name: str) -> Path:
    """The path of a shipped model file (``c3net.onnx``, ``pdn.onnx``; ``c3net.pt`` in a checkout only)."""
    return models_dir() / name


def checkout_path(relative: str, what: str, option: str) -> Path:
    """``relative`` inside the checkout's parent folder or the checkout (``../shared/...``, ``models/x``).

    ``relative`` starts with ``../`` for the checkout's parent. ConfigError naming ``what`` and the
    ``option`` that gives the path when this is an installed package, which has no checkout.
    """
    root = checkout_root()
    if root is None:
        raise ConfigError(
            f"{what}: the default {relative} exists only beside a source checkout, and this is an installed "
            f"package ({Path(uav_tracker.__file__).parent}); give {option}"
        )
    return (root / relative).resolve() if relative.startswith("..") else root / relative
