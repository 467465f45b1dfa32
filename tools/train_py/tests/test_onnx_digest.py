"""files.onnx_sha256: every export records field.onnx's SHA-256, the reader checks
its form and the file references' grammar, and the size caps hold for every file the exporter writes.
The migration of older folders is tested in test_migrate.py."""

from __future__ import annotations

import hashlib
import json

import pytest
import torch

from nca_lab.fixtures import golden_model
from nca_lab.manifest import update_manifest
from nca_lab.model_format import FILE_LIMITS, ModelFormatError, check_file_ref, export_model_folder, load_model_document, model_document
from nca_lab.onnx_field import field_onnx_bytes

from conftest import REPO


def _export(tmp_path, name="m", target=True):
    target_rgb = torch.rand(1, 3, 80, 96, generator=torch.Generator().manual_seed(1)) if target else None
    return export_model_folder(golden_model(), tmp_path / name, {"source": "test", "solver": "rk4", "dt": 1.0}, target_rgb)


def test_every_export_records_the_digest_of_the_file_it_writes(tmp_path):
    path = _export(tmp_path)
    files = json.loads(path.read_text())["files"]
    onnx = (path.parent / "field.onnx").read_bytes()
    assert files == {"onnx": "field.onnx", "onnx_sha256": hashlib.sha256(onnx).hexdigest(), "thumbnail": "target.png"}
    assert onnx == field_onnx_bytes(golden_model())  # deterministic: the same weights, the same bytes


@pytest.mark.parametrize("limit,match", [("max_onnx_bytes", "field.onnx would be"), ("max_thumbnail_bytes", "target.png would be"), ("max_json_bytes", "model.json would be")])
def test_the_exporter_writes_no_file_over_the_loaders_byte_caps(tmp_path, monkeypatch, limit, match):
    monkeypatch.setitem(FILE_LIMITS, limit, 1000)
    with pytest.raises(ModelFormatError, match=match):
        _export(tmp_path)
    assert not (tmp_path / "m").exists()


def test_the_manifest_writer_refuses_a_manifest_over_its_cap(tmp_path, monkeypatch):
    mj = _export(tmp_path / "models")
    monkeypatch.setitem(FILE_LIMITS, "max_manifest_bytes", 100)
    with pytest.raises(ValueError, match="bytes; the demo reads at most 100"):
        update_manifest(tmp_path / "models" / "manifest.json", mj)
    assert not (tmp_path / "models" / "manifest.json").exists()


def test_the_manifest_writer_refuses_paths_the_demo_refuses(tmp_path):
    mj = _export(tmp_path / "models", "with space")
    with pytest.raises(ValueError, match="path must be a relative path"):
        update_manifest(tmp_path / "models" / "manifest.json", mj)
    mj = _export(tmp_path / "models", "ok")
    with pytest.raises(ValueError, match="no '.' or '..' segment"):
        update_manifest(tmp_path / "elsewhere" / "manifest.json", mj)  # ../models/ok/model.json


HOSTILE_REFS = ["", "/field.onnx", "https://x.invalid/f.onnx", "..\\f.onnx", "a\\b", " field.onnx", "field.onnx ", "f\tx", "ja\tvascript:x",
                "../f.onnx", "a/../../f.onnx", "./f.onnx", "a//b", "a/", "%2e%2e/f.onnx", "f.onnx?x=1", "f.onnx#x", "f\u00e9.onnx", "f\x00.onnx", "//x.invalid/f"]


@pytest.mark.parametrize("ref", HOSTILE_REFS)
def test_the_reader_refuses_hostile_file_references(ref):
    doc = model_document(golden_model(), "x", {"source": "test"}, {"onnx": "field.onnx", "onnx_sha256": "0" * 64, "thumbnail": ref})
    with pytest.raises(ModelFormatError, match="files.thumbnail must be a relative path"):
        load_model_document(doc)


@pytest.mark.parametrize("ref", ["field.onnx", "a/b/field.onnx", "x-y_z~1.onnx", ".hidden", "a..b"])
def test_plain_file_references_pass(ref):
    assert check_file_ref(ref, "files.onnx") == ref


@pytest.mark.parametrize(
    "files,match",
    [
        ({"onnx": "field.onnx", "onnx_sha256": "A" * 64}, "64 lowercase hex"),
        ({"onnx": "field.onnx", "onnx_sha256": "0" * 63}, "64 lowercase hex"),
        ({"onnx": "field.onnx", "onnx_sha256": 5}, "64 lowercase hex"),
        ({"onnx_sha256": "0" * 64}, "without files.onnx"),
    ],
)
def test_the_reader_checks_the_digests_form(files, match):
    with pytest.raises(ModelFormatError, match=match):
        load_model_document(model_document(golden_model(), "x", {"source": "test"}, files))


def test_every_model_folder_in_the_repository_carries_its_current_digest():
    folders = [p.parent for p in (REPO / "public" / "models").glob("*/model.json")]
    folders += [p.parent for p in (REPO / "public" / "models" / "replicates").glob("*/model.json")]
    folders += [p.parent for p in (REPO / "tests").glob("**/model.json")]
    assert len(folders) >= 5
    for folder in folders:
        files = json.loads((folder / "model.json").read_text())["files"]
        assert files["onnx_sha256"] == hashlib.sha256((folder / files["onnx"]).read_bytes()).hexdigest(), folder
