"""A full disk is one line, not a traceback: nca-train, nca-eval, nca-export and nca-study with their output on
a small tmpfs exit 2 with `error: [Errno 28] No space left on device ...` naming the file, training
also says which checkpoint is intact, nothing half-written is left, and a resume after room is
made continues from that checkpoint. Needs root to mount the tmpfs (the project's machines run
as root); elsewhere the module is skipped, saying why."""

from __future__ import annotations

import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from nca_lab.cli import evaluate as eval_cli
from nca_lab.cli import export as export_cli
from nca_lab.cli import study as study_cli
from nca_lab.cli import train as train_cli
from nca_lab.safe_load import load_checkpoint
from conftest import TINY_EVAL, cli_error

# A pool of 16 states at 32 px is 786 kB: 1.2 MB holds the first checkpoint-and-pool pair but not
# the second pool, which is written before the first goes.
FILLING_TRAIN_FLAGS = [
    "--iterations", "4", "--image-size", "32", "--seed-size", "32", "--pool-size", "16", "--batch-size", "2", "--reseed-every", "2",
    "--rollout-min", "2", "--rollout-max", "3", "--loss-samples", "64", "--checkpoint-every", "2", "--no-progress",
]  # fmt: skip


@pytest.fixture
def small_disk(tmp_path):
    """A tmpfs of 1.2 MB; yields (mount point, resize(size))."""
    point = tmp_path / f"disk-{uuid.uuid4().hex[:6]}"
    point.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1200k", "tmpfs", str(point)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip() or 'mount failed'}): the full-disk tests need root")

    def resize(size: str) -> None:
        subprocess.run(["mount", "-o", f"remount,size={size}", str(point)], check=True)

    yield point, resize
    subprocess.run(["umount", "-l", str(point)], check=False)


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_training_on_a_full_disk_says_so_and_which_checkpoint_is_intact_then_resumes(small_disk, textures_dir, monkeypatch, capsys):
    point, resize = small_disk
    out = point / "run"
    argv = [textures_dir / "bubbly_0101.jpg", *FILLING_TRAIN_FLAGS, "--out-dir", out]
    err = cli_error(train_cli.main, argv, monkeypatch, capsys)
    assert "[Errno 28] No space left on device" in err and "saving iteration 4" in err and str(out / "pool-00000004.pt") in err, err
    assert "the checkpoint of iteration 2 is intact: nca-train --resume continues from it" in err, err
    assert leftovers(out) == [] and not (out / "pool-00000004.pt").exists()
    assert load_checkpoint(out / "checkpoint.pt")["iteration"] == 2
    resize("8m")
    monkeypatch.setattr(sys, "argv", ["nca-train", *map(str, argv), "--resume"])
    train_cli.main()
    done = load_checkpoint(out / "checkpoint.pt")
    assert done["iteration"] == 4 and done["exact_resume"] is True


def test_evaluation_and_export_on_a_full_disk_are_one_line(small_disk, trained, textures_dir, monkeypatch, capsys):
    point, _ = small_disk
    filler = point / "filler"
    subprocess.run(["dd", "if=/dev/zero", f"of={filler}", "bs=1k", "count=2000"], capture_output=True)  # fills the disk (dd stops at its end)
    err = cli_error(eval_cli.main, [trained / "export", *TINY_EVAL, "--textures-dir", textures_dir, "--out", point / "eval"], monkeypatch, capsys)
    assert "[Errno 28] No space left on device" in err and str(point / "eval") in err, err
    err = cli_error(export_cli.main, [trained / "checkpoint.pt", "--out", point / "model"], monkeypatch, capsys)
    assert "[Errno 28] No space left on device" in err and str(point / "model") in err, err
    for folder in (point / "eval", point / "model"):
        assert not folder.exists() or leftovers(folder) == []


@pytest.mark.parametrize("filler_kb", [2000, 1180], ids=["full", "20-kB-left"])  # nothing fits; a few tables fit
def test_a_study_on_a_full_disk_is_one_line_and_leaves_only_whole_files(filler_kb, small_disk, trained, textures_dir, tmp_path, monkeypatch, capsys):
    point, resize = small_disk
    eval_cli_argv = [trained / "export", *TINY_EVAL, "--textures-dir", textures_dir, "--out", tmp_path / "eval"]
    monkeypatch.setattr(sys, "argv", ["nca-eval", *map(str, eval_cli_argv)])
    eval_cli.main()
    capsys.readouterr()
    subprocess.run(["dd", "if=/dev/zero", f"of={point / 'filler'}", "bs=1k", f"count={filler_kb}"], capture_output=True)
    out = point / "study"
    err = cli_error(study_cli.main, ["--from-eval", tmp_path / "eval", "--out", out], monkeypatch, capsys)
    assert "[Errno 28] No space left on device" in err and str(out) in err, err
    assert not out.exists() or leftovers(out) == []
    written = {p.name: p.read_bytes() for p in out.iterdir()} if out.exists() else {}
    resize("8m")
    monkeypatch.setattr(sys, "argv", ["nca-study", "--from-eval", str(tmp_path / "eval"), "--out", str(out)])
    study_cli.main()
    assert (out / "tables.md").exists() and (out / "loss_vs_dt.png").exists()
    # What the full disk let through was whole: each file is the one the finished run wrote.
    assert {name: (out / name).read_bytes() for name in written} == written
