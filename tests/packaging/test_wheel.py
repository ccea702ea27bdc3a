"""The wheel: built from this tree, installed into a fresh virtual environment, run from elsewhere.

What a deployment does (``pip wheel`` + ``pip install`` on the companion computer), offline: the wheel is
built with this environment's setuptools (``--no-build-isolation``) and installed with ``--no-deps``; the
fresh environment then sees this one's dependencies through a ``.pth`` line written after the install
(a ``.pth`` path entry does not run the ``.pth`` files in it, so this checkout's editable-install finder
stays out). Nothing of the source tree is on the path: ``uav_tracker`` must come from the wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

pytestmark = [pytest.mark.packaging, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "uav_tracker", "sitl", "uav_lab", "models")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build")


def _venv_python(venv: Path) -> Path:
    return venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def _run(cmd: list[str], cwd: Path, timeout_s: float = 120) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout_s)


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Build the wheel from a copy of the tree, install it into a fresh venv; the paths involved."""
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    src.mkdir()
    for name in SOURCES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=IGNORE)
        else:
            shutil.copy2(path, src / name)
    dist = root / "dist"
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
              "-q", "-w", str(dist), str(src)], cwd=root)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("uav_tracker-*.whl")
    venv = root / "venv"
    r = _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=root)
    assert r.returncode == 0, r.stderr
    python = _venv_python(venv)
    r = _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "-q",
              str(wheel)], cwd=root)
    assert r.returncode == 0, r.stdout + r.stderr
    r = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=root)
    site = Path(r.stdout.strip())
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "_test_dependencies.pth").write_text("".join(f"{p}\n" for p in sorted(ours)))
    elsewhere = root / "elsewhere"
    elsewhere.mkdir()
    return {"wheel": wheel, "venv": venv, "python": python, "site": site, "cwd": elsewhere,
            "script": python.parent / "uav-tracker"}


def test_wheel_carries_the_models_and_requires_no_torch(installed: dict[str, Path]) -> None:
    with zipfile.ZipFile(installed["wheel"]) as z:
        names = set(z.namelist())
        (metadata,) = [n for n in names if n.endswith(".dist-info/METADATA")]
        requires = [line for line in z.read(metadata).decode().splitlines() if line.startswith("Requires-Dist:")]
    for model in ("c3net.onnx", "pdn.onnx"):
        info = f"uav_tracker/_models/{model}"
        assert info in names, f"{info} is not in the wheel"
        with zipfile.ZipFile(installed["wheel"]) as z:
            assert z.read(info) == (REPO / "models" / model).read_bytes()
    assert not any(n.startswith("models/") for n in names), "a top-level models/ package would clash in site-packages"
    onboard = [r for r in requires if "extra ==" not in r]
    assert onboard and not [r for r in onboard if "torch" in r or "onnx>" in r], onboard


def test_installed_package_is_the_wheel_and_finds_its_models(installed: dict[str, Path]) -> None:
    code = (
        "import json, uav_tracker, uav_tracker.resources as r\n"
        "from uav_tracker.model.predictor import DEFAULT_MODEL_PATH, load_predictor\n"
        "from uav_tracker.perception.pdn import DEFAULT_PDN_PATH\n"
        "p = load_predictor()\n"
        "print(json.dumps({'package': uav_tracker.__file__, 'c3net': str(DEFAULT_MODEL_PATH),\n"
        "                  'pdn': str(DEFAULT_PDN_PATH), 'checkout': str(r.checkout_root()), 'hash': p.model_hash}))\n"
    )
    r = _run([str(installed["python"]), "-c", code], cwd=installed["cwd"])
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    site = installed["site"].resolve()
    assert Path(out["package"]).resolve().is_relative_to(site), out
    assert Path(out["c3net"]).resolve() == site / "uav_tracker" / "_models" / "c3net.onnx"
    assert Path(out["pdn"]).resolve() == site / "uav_tracker" / "_models" / "pdn.onnx"
    assert out["checkout"] == "None"


def test_replay_from_the_wheel_never_imports_torch(installed: dict[str, Path]) -> None:
    code = (
        "import sys\n"
        "from uav_tracker.cli import main\n"
        "for method in ('c3net', 'pdn'):\n"
        "    rc = main(['replay', 'synthetic', '--frames', '20', '--method', method, '--json', '--no-progress'])\n"
        "    assert rc == 0, (method, rc)\n"
        "print('TORCH' if 'torch' in sys.modules else 'NO-TORCH')\n"
    )
    r = _run([str(installed["python"]), "-c", code], cwd=installed["cwd"])
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[-1] == "NO-TORCH", r.stdout
    metrics = [json.loads(line) for line in lines[:-1] if line.startswith("{")]
    assert len(metrics) == 2 and all(m["frames"] == 20 for m in metrics), r.stdout


def test_console_script_run_help(installed: dict[str, Path]) -> None:
    r = _run([str(installed["script"]), "run", "--help"], cwd=installed["cwd"])
    assert r.returncode == 0, r.stderr
    assert "--connect" in r.stdout and "--config" in r.stdout


def test_checkout_only_files_are_a_clear_error(installed: dict[str, Path]) -> None:
    r = _run([str(installed["script"]), "replay", "synthetic", "--frames", "5", "--method", "tinyyolo"],
             cwd=installed["cwd"])
    assert r.returncode == 2, r.stdout + r.stderr
    err = r.stderr.strip().splitlines()[-1]
    assert "installed package" in err and "--yolo-dir" in err, err
    code = "from uav_tracker.model.predictor import load_predictor\nload_predictor(backend='torch')\n"
    r = _run([str(installed["python"]), "-c", code], cwd=installed["cwd"])
    assert r.returncode != 0 and "ConfigError" in r.stderr and "--model" in r.stderr, r.stderr


def test_a_checkout_reads_the_top_level_models_folder() -> None:
    """The editable install (README, CI) and a plain checkout: ``models/`` itself, the one source of truth."""
    from uav_tracker.model.predictor import DEFAULT_MODEL_PATH
    from uav_tracker.perception.pdn import DEFAULT_PDN_PATH
    from uav_tracker.resources import checkout_root, models_dir, packaged_models_dir

    assert checkout_root() == REPO and packaged_models_dir() is None
    assert models_dir() == REPO / "models"
    assert DEFAULT_MODEL_PATH == REPO / "models" / "c3net.onnx" and DEFAULT_MODEL_PATH.is_file()
    assert DEFAULT_PDN_PATH == REPO / "models" / "pdn.onnx" and DEFAULT_PDN_PATH.is_file()
