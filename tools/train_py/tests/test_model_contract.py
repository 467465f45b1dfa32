"""One contract for both sides: the limits the TypeScript loader enforces are the
ones the Python reader and every exporter enforce, and no exporter writes a file the loader
refuses (NaN included, which is not JSON)."""

from __future__ import annotations

import json
import math
import re

import pytest
import torch

from nca_lab.fixtures import golden_model
from nca_lab.manifest import update_manifest
from nca_lab.model import MODEL_LIMITS, NCAConfig
from nca_lab.model_format import FILE_LIMITS, ModelFormatError, export_model_folder, load_model_file

from conftest import REPO


def _typescript_limits() -> dict[str, int]:
    """The loader's MODEL_LIMITS object (generated into src/model/constants.generated.ts, which
    src/model/model.ts exports), read from the source (values: integer products)."""
    assert "export { FILTERS, MODEL_LIMITS } from './constants.generated.js';" in (REPO / "src" / "model" / "model.ts").read_text()
    text = (REPO / "src" / "model" / "constants.generated.ts").read_text()
    body = re.search(r"export const MODEL_LIMITS = \{(.*?)\} as const;", text, re.S)
    assert body, "MODEL_LIMITS not found in src/model/constants.generated.ts"
    limits = {}
    for key, expr in re.findall(r"^\s*(\w+):\s*([^,]+),", body.group(1), re.M):
        assert re.fullmatch(r"[\d\s*]+", expr), f"{key}: {expr!r} is not a product of integers"
        limits[key] = math.prod(int(x) for x in expr.split("*"))
    return limits


def test_python_limits_are_the_typescript_loaders():
    ts = _typescript_limits()
    assert (ts["minChannels"], ts["maxChannels"]) == MODEL_LIMITS["channels"]
    assert (ts["minHidden"], ts["maxHidden"]) == MODEL_LIMITS["hidden"]
    assert (ts["minNoiseLevel"], ts["maxNoiseLevel"]) == MODEL_LIMITS["noise_level"]
    assert ts["maxJsonChars"] == FILE_LIMITS["max_json_chars"]
    assert ts["maxNameChars"] == FILE_LIMITS["max_name_chars"]
    # The byte caps src/load/fetch-capped.ts applies before reading a body.
    assert ts["maxJsonBytes"] == FILE_LIMITS["max_json_bytes"]
    assert ts["maxOnnxBytes"] == FILE_LIMITS["max_onnx_bytes"]
    assert ts["maxThumbnailBytes"] == FILE_LIMITS["max_thumbnail_bytes"]
    assert ts["maxManifestBytes"] == FILE_LIMITS["max_manifest_bytes"]
    json_read = (REPO / "src" / "model" / "json-read.ts").read_text()
    assert ts["maxStringChars"] == FILE_LIMITS["max_string_chars"]
    assert "maxLength: number = MODEL_LIMITS.maxStringChars" in json_read  # asString's default cap


def _strict_json(path):
    def refuse(name):
        raise AssertionError(f"{path} holds {name}, which is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def _set(attr, value):
    def change(model, training, kw):
        setattr(model.config, attr, value)  # past NCAConfig's own check, as a caller could

    return change


def _weight(value):
    def change(model, training, kw):
        with torch.no_grad():
            model.w2.weight[0, 0] = value

    return change


def _training(key, value):
    return lambda model, training, kw: training.update({key: value})


def _name(n):
    return lambda model, training, kw: kw.update(name="x" * n)


REFUSED = [
    ("noise nan", _set("noise_level", float("nan")), "noise_level"),
    ("noise 0", _set("noise_level", 0.0), "noise_level"),
    ("noise -1", _set("noise_level", -1.0), "noise_level"),
    ("noise 1000", _set("noise_level", 1000.0), "noise_level"),
    ("noise inf", _set("noise_level", float("inf")), "noise_level"),
    ("channels 65", _set("channels", 65), "channels"),
    ("channels 1", _set("channels", 1), "channels"),
    ("hidden 1025", _set("hidden", 1025), "hidden"),
    ("nan weight", _weight(float("nan")), "non-finite"),
    ("inf weight", _weight(float("inf")), "non-finite"),
    ("name 257", _name(257), "name is 257 characters"),
    ("dt nan", _training("dt", float("nan")), "training.dt"),
    ("dt text", _training("dt", "one"), "training.dt"),
    ("texture 2000", _training("texture", "t" * 2000), "training.texture"),
    ("source missing", _training("source", None), "training.source"),
    ("solver unknown", _training("solver", "rk5"), "training.solver must be one of"),
    ("solver upper case", _training("solver", "RK4"), "training.solver must be one of"),
]


@pytest.mark.parametrize("label,change,match", REFUSED, ids=[r[0] for r in REFUSED])
def test_exporters_refuse_what_the_loader_refuses_and_write_nothing(tmp_path, label, change, match):
    model, training, kw = golden_model(), {"source": "test", "solver": "euler", "dt": 1.0}, {}
    change(model, training, kw)
    with pytest.raises(ModelFormatError, match=match):
        export_model_folder(model, tmp_path / "m", training, **kw)
    assert not (tmp_path / "m").exists()


def test_non_finite_metadata_is_written_as_null_never_as_nan(tmp_path):
    training = {"source": "test", "dt": 1.0, "final_loss": float("nan"), "iterations": None, "extra": [1.0, float("inf")], "texture": "bubbly_0101.jpg"}
    path = export_model_folder(golden_model(), tmp_path / "m", training)
    doc = _strict_json(path)
    assert doc["training"]["final_loss"] is None and doc["training"]["extra"] == [1.0, None]
    load_model_file(path)
    update_manifest(tmp_path / "manifest.json", path)
    assert _strict_json(tmp_path / "manifest.json")["models"][0]["final_loss"] is None
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == ["field.onnx", "model.json"]


def test_the_largest_legal_model_exports_and_reads_back(tmp_path):
    from nca_lab.model import NoiseNCA

    c, h = MODEL_LIMITS["channels"][1], MODEL_LIMITS["hidden"][1]
    model = NoiseNCA(NCAConfig(c, h, MODEL_LIMITS["noise_level"][1]))
    path = export_model_folder(model, tmp_path / "big", {"source": "test", "dt": 1.0}, name="n" * FILE_LIMITS["max_name_chars"])
    assert len(path.read_text()) < FILE_LIMITS["max_json_chars"]
    back, _ = load_model_file(path)
    assert (back.config.channels, back.config.hidden, back.config.noise_level) == (c, h, 100.0)


@pytest.mark.parametrize("text,match", [('{"format": "noise-nca", "noise_level": NaN}', "not valid JSON"), ("{" + " " * 100 + "}", "format must be")])
def test_the_reader_refuses_bare_nan_and_reads_no_oversized_file(tmp_path, text, match, monkeypatch):
    (tmp_path / "model.json").write_text(text)
    monkeypatch.setitem(FILE_LIMITS, "max_json_chars", 1000)
    with pytest.raises(ModelFormatError, match=match):
        load_model_file(tmp_path)
    (tmp_path / "model.json").write_text(" " * 4001)
    with pytest.raises(ModelFormatError, match="4001 bytes; the loader reads at most 1000 characters"):
        load_model_file(tmp_path)
