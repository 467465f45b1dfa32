"""The repository stands alone: no tracked file (code, scripts, docs, CI, committed training
metadata and checkpoints included) points at a folder beside the checkout, and the benchmark
textures the defaults name are in it."""

from __future__ import annotations

import subprocess

from conftest import REPO, TEXTURES
from nca_lab.study import PAPER_TEXTURES, find_texture

BESIDE = b"../" + b"shared"  # spelled in two so this file does not hold it


def test_no_tracked_file_points_beside_the_checkout():
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout.decode().split("\0")
    assert len(files) > 100, "git ls-files listed the repository"
    offenders = [f for f in files if f and (REPO / f).is_file() and BESIDE in (REPO / f).read_bytes()]
    assert offenders == []


def test_the_benchmark_textures_are_in_the_repository():
    assert TEXTURES == REPO / "data" / "textures"
    assert len(sorted(TEXTURES.glob("*.jpg"))) == 45
    for name in PAPER_TEXTURES:
        assert find_texture(TEXTURES, name).is_file()
