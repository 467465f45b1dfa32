"""The Python package as a user gets it: a wheel built from tools/train_py, installed into a fresh
virtual environment outside the repository, its commands run from a folder with no source tree
on the path: nca-train (2 iterations at 16 px on a repository texture), then nca-export and
nca-eval on what it trained.

No network: the wheel is installed with --no-deps --no-index, and the fresh environment finds
the dependencies (torch alone is 3 GB) in the project environment's site-packages through a
plain path line in a .pth file. A path line adds that folder to sys.path without running its
own .pth files, so the project's editable install of nca_lab (a .pth hook there) is not seen:
the test checks that nca_lab comes from the wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

from conftest import REPO, TEXTURES

PACKAGE = REPO / "tools" / "train_py"


def _run(argv: list[str], cwd: Path, env: dict[str, str]) -> str:
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{' '.join(argv)}\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_the_wheel_installs_outside_the_repository_and_its_commands_run(tmp_path):
    # Built from a copy: setuptools writes build/ and *.egg-info beside the sources it builds,
    # which must land neither in the repository nor, stale, in a later wheel.
    source = tmp_path / "source"
    shutil.copytree(PACKAGE / "nca_lab", source / "nca_lab", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(PACKAGE / "pyproject.toml", source)
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet", "-w", str(wheels), str(source)], tmp_path, dict(os.environ))
    [wheel] = sorted(wheels.glob("nca_lab-*.whl"))
    assert not any(name.startswith(("tests/", "tools/")) for name in _wheel_files(wheel)), "the wheel ships the package only"

    env_dir = tmp_path / "env"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    fresh_site = Path(sysconfig.get_path("purelib", vars={"base": str(env_dir), "platbase": str(env_dir)}))
    (fresh_site / "project-dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    python = env_dir / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{env_dir / 'bin'}{os.pathsep}{env['PATH']}"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "--quiet", str(wheel)], tmp_path, env)

    work = tmp_path / "work"
    work.mkdir()
    where = _run([str(python), "-c", "import nca_lab; print(nca_lab.__file__)"], work, env).strip()
    assert Path(where).is_relative_to(env_dir), f"nca_lab came from {where}, not the wheel"

    bin_dir = env_dir / "bin"
    flags = ["--iterations", "2", "--image-size", "16", "--seed-size", "16", "--pool-size", "4", "--batch-size", "2",
             "--rollout-min", "2", "--rollout-max", "3", "--loss-samples", "64", "--checkpoint-every", "2", "--no-progress"]  # fmt: skip
    _run([str(bin_dir / "nca-train"), str(TEXTURES / "bubbly_0101.jpg"), *flags, "--out-dir", "run"], work, env)
    _run([str(bin_dir / "nca-export"), "run/checkpoint.pt", "--out", "model", "--textures-dir", str(TEXTURES)], work, env)
    assert json.loads((work / "model" / "model.json").read_text())["training"]["iterations"] == 2
    tiny_eval = ["--horizon", "2", "--window", "1", "--loss-every", "1", "--runs", "1", "--size", "16", "--solvers", "euler", "--dts", "1", "--no-progress"]
    _run([str(bin_dir / "nca-eval"), "model", *tiny_eval, "--textures-dir", str(TEXTURES), "--out", "eval"], work, env)
    rows = json.loads((work / "eval" / "results.json").read_text())
    assert len(rows) == 1 and rows[0]["test_solver"] == "euler"


def _wheel_files(wheel: Path) -> list[str]:
    import zipfile

    with zipfile.ZipFile(wheel) as z:
        return z.namelist()
