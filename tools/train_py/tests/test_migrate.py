"""The migration of model folders written by an older nca-export (nca_lab/migrate.py, python -m nca_lab
migrate, scripts/migrate-models.sh): the digest is recorded, a pre-angle field.onnx is rebuilt with the
angle input, every step is idempotent, and no stale or foreign field.onnx is ever blessed."""

from __future__ import annotations

import json
import subprocess
import sys

import onnx
import pytest
import torch

from nca_lab.fixtures import golden_model
from nca_lab.migrate import CURRENT, DIGEST_ADDED, DIGEST_CORRECTED, REBUILT, migrate_model_folder
from nca_lab.model_format import ModelFormatError, export_model_folder, load_model_file, onnx_digest
from nca_lab.onnx_field import field_onnx_bytes

from conftest import REPO


def _export(tmp_path, name="m"):
    target = torch.rand(1, 3, 40, 48, generator=torch.Generator().manual_seed(1))
    return export_model_folder(golden_model(), tmp_path / name, {"source": "test", "solver": "rk4", "dt": 1.0}, target)


def _edit_files(path, **changes):
    doc = json.loads(path.read_text())
    for key, value in changes.items():
        if value is None:
            del doc["files"][key]
        else:
            doc["files"][key] = value
    path.write_text(json.dumps(doc, indent=1))


def _pre_angle_folder(tmp_path, name="old", digest=True):
    """A folder as the nca-export of before the angle input wrote it (with or without its digest)."""
    path = _export(tmp_path, name)
    old = field_onnx_bytes(golden_model(), angle_input=False)
    (path.parent / "field.onnx").write_bytes(old)
    _edit_files(path, onnx_sha256=onnx_digest(old) if digest else None)
    return path


def test_the_pre_angle_graph_is_the_current_one_without_the_angle():
    old, new = (onnx.load_from_string(field_onnx_bytes(golden_model(), flag)).graph for flag in (False, True))
    assert [i.name for i in old.input] == ["state", "inv_dx", "inv_dy"] and len(old.node) == 24 and len(old.initializer) == 13
    assert [i.name for i in new.input] == ["state", "inv_dx", "inv_dy", "angle"] and len(new.node) == 39 and len(new.initializer) == 15
    assert [t.SerializeToString() for t in new.initializer[:13]] == [t.SerializeToString() for t in old.initializer]


def test_migration_adds_the_digest_once_and_keeps_the_rest(tmp_path):
    path = _export(tmp_path)
    exported = json.loads(path.read_text())
    _edit_files(path, onnx_sha256=None)  # a folder of an nca-export of before the digest
    assert migrate_model_folder(path.parent) == DIGEST_ADDED
    assert json.loads(path.read_text()) == exported
    before = path.stat().st_mtime_ns
    assert migrate_model_folder(path.parent) == CURRENT
    assert path.stat().st_mtime_ns == before  # nothing written
    assert sorted(p.name for p in path.parent.iterdir()) == ["field.onnx", "model.json", "target.png"]


@pytest.mark.parametrize("digest", [True, False])
def test_migration_rebuilds_a_pre_angle_field_onnx_once(tmp_path, digest):
    path = _pre_angle_folder(tmp_path, digest=digest)
    exported = _export(tmp_path, "fresh")  # what today's nca-export writes for the same weights
    assert migrate_model_folder(path.parent) == REBUILT
    assert (path.parent / "field.onnx").read_bytes() == (exported.parent / "field.onnx").read_bytes()
    doc, want = (json.loads(p.read_text()) for p in (path, exported))
    assert doc["files"] == want["files"] and doc["weights"] == want["weights"]
    before = [(p.name, p.stat().st_mtime_ns) for p in sorted(path.parent.iterdir())]
    assert migrate_model_folder(path.parent) == CURRENT
    assert [(p.name, p.stat().st_mtime_ns) for p in sorted(path.parent.iterdir())] == before


def test_migration_rebuilds_a_pre_angle_graph_that_its_recorded_digest_binds(tmp_path):
    # A pre-angle graph whose bytes are not what this onnx package writes (here: a producer version
    # set), but that model.json's digest binds: rebuilt from model.json's weights.
    path = _pre_angle_folder(tmp_path)
    m = onnx.load_from_string((path.parent / "field.onnx").read_bytes())
    m.producer_version = "older"
    data = m.SerializeToString()
    (path.parent / "field.onnx").write_bytes(data)
    _edit_files(path, onnx_sha256=onnx_digest(data))
    assert migrate_model_folder(path.parent) == REBUILT
    assert (path.parent / "field.onnx").read_bytes() == field_onnx_bytes(golden_model())


def test_an_interrupted_rebuild_is_finished_by_the_next_run(tmp_path):
    # field.onnx replaced, model.json not yet: the file is the current graph, the digest the old one's.
    path = _pre_angle_folder(tmp_path)
    (path.parent / "field.onnx").write_bytes(field_onnx_bytes(golden_model()))
    assert migrate_model_folder(path.parent) == DIGEST_CORRECTED
    assert json.loads(path.read_text())["files"]["onnx_sha256"] == onnx_digest(field_onnx_bytes(golden_model()))


def _flip_a_weight_bit(path):
    """field.onnx with one bit of a W2 weight flipped: a stale or edited file, the graph otherwise intact."""
    onnx_path = path.parent / "field.onnx"
    m = onnx.load_from_string(onnx_path.read_bytes())
    w2 = next(t for t in m.graph.initializer if t.name == "w2")
    raw = bytearray(w2.raw_data)
    raw[5] ^= 1
    w2.raw_data = bytes(raw)
    onnx_path.write_bytes(data := m.SerializeToString())
    return data


@pytest.mark.parametrize("kind", ["current", "pre-angle", "pre-angle, digest of the edited file", "other graph"])
def test_migration_refuses_a_field_onnx_that_is_not_the_weights_graph(tmp_path, kind):
    if kind == "current":
        path = _export(tmp_path)
        _edit_files(path, onnx_sha256=None)
        _flip_a_weight_bit(path)
    elif kind == "other graph":  # the digest binds it, but it is no field graph of before the angle
        path = _export(tmp_path)
        m = onnx.load_from_string((path.parent / "field.onnx").read_bytes())
        m.graph.node[-1].op_type = "Relu"
        data = m.SerializeToString()
        (path.parent / "field.onnx").write_bytes(data)
        _edit_files(path, onnx_sha256=onnx_digest(data))
    else:
        path = _pre_angle_folder(tmp_path)
        data = _flip_a_weight_bit(path)
        if kind.endswith("edited file"):  # a pre-angle graph the digest binds: rebuilt, not refused
            _edit_files(path, onnx_sha256=onnx_digest(data))
            assert migrate_model_folder(path.parent) == REBUILT
            return
    files = {p.name: p.read_bytes() for p in path.parent.iterdir()}
    with pytest.raises(ModelFormatError, match="is neither the field graph"):
        migrate_model_folder(path.parent)
    assert {p.name: p.read_bytes() for p in path.parent.iterdir()} == files  # nothing written


def test_migration_command_reports_each_folder_and_fails_on_a_refused_one(tmp_path):
    good, old, bad = _export(tmp_path, "good").parent, _pre_angle_folder(tmp_path, "old").parent, tmp_path / "bad"
    bad.mkdir()
    (bad / "model.json").write_text("{")
    env = {"PYTHONPATH": str(REPO / "tools" / "train_py")}
    cmd = [sys.executable, "-m", "nca_lab", "migrate", str(good), str(old), str(bad)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 1
    assert f"{good}: current" in r.stdout and f"{old}: rebuilt with the angle input" in r.stdout and f"{bad}: refused" in r.stderr
    r = subprocess.run(cmd[:-1], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0 and f"{old}: current" in r.stdout


def test_every_model_folder_in_the_repository_is_migrated():
    """Each folder's field.onnx is exactly the current graph of its model.json's weights (run
    scripts/migrate-models.sh on a folder exported by an older nca-export)."""
    folders = [p.parent for p in (REPO / "public" / "models").glob("*/model.json")]
    folders += [p.parent for p in (REPO / "public" / "models" / "replicates").glob("*/model.json")]
    folders += [p.parent for p in (REPO / "tests").glob("**/model.json")]
    assert len(folders) >= 5
    for folder in folders:
        model, _ = load_model_file(folder)
        assert (folder / "field.onnx").read_bytes() == field_onnx_bytes(model), f"{folder}: run scripts/migrate-models.sh"
