"""The evaluation cache: results are reused only for the same weights, target
image content, loss, training labels and settings, never by folder name; partials are written
atomically; a corrupt partial is named in a warning, discarded and recomputed."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from nca_lab.eval_config import EvalConfig
from nca_lab.evaluate import evaluate
from nca_lab.model_format import export_model_folder

from conftest import active_model

META = {"source": "test", "texture": "target.jpg", "solver": "euler", "dt": 1.0}


def _cfg(tmp_path: Path, models: list[str], **kw) -> EvalConfig:
    base = EvalConfig(
        models=models, textures_dir=str(tmp_path / "textures"), out=str(tmp_path / "eval"), solvers=("euler",), dts=(1.0,),
        horizon=2.0, window=1.0, loss_every=1.0, runs=2, size=16, progress=False, device="cpu",
    )  # fmt: skip
    return replace(base, **kw)


@pytest.fixture
def setup(tmp_path, textures_dir):
    (tmp_path / "textures").mkdir()
    shutil.copy(textures_dir / "bubbly_0101.jpg", tmp_path / "textures" / "target.jpg")
    path = str(export_model_folder(active_model(seed=1), tmp_path / "m" / "model", META).parent)
    return tmp_path, path


def _marked(partial: Path) -> None:
    """Put a marker score in a partial: a rerun that reads it back returns 123."""
    doc = json.loads(partial.read_text())
    doc["rows"][0]["score"] = 123.0
    partial.write_text(json.dumps(doc))


CORRUPT = {
    "truncated": lambda text: text[:25],
    "not utf-8": lambda text: "\udcff",  # written with errors="surrogateescape": a 0xff byte
    "a list": lambda text: "[1, 2]",
    "rows missing": lambda text: json.dumps({k: v for k, v in json.loads(text).items() if k != "rows"}),
    "too few rows": lambda text: json.dumps({**json.loads(text), "rows": json.loads(text)["rows"][:1]}),
    "rows not objects": lambda text: json.dumps({**json.loads(text), "rows": [1, 2]}),
    "empty": lambda text: "",
}


@pytest.mark.parametrize("kind", list(CORRUPT))
def test_a_corrupt_partial_is_named_discarded_and_recomputed(setup, kind):
    tmp_path, path = setup
    first = evaluate(_cfg(tmp_path, [path]))
    partial = tmp_path / "eval" / "partial" / "model.json"
    partial.write_text(CORRUPT[kind](partial.read_text()), errors="surrogateescape")
    with pytest.warns(UserWarning, match=rf"{partial}.* is unreadable .*discarding it and evaluating again"):
        again = evaluate(_cfg(tmp_path, [path]))
    assert again == first
    assert json.loads(partial.read_text())["rows"] == first, "the partial is written anew"
    assert sorted(p.name for p in partial.parent.iterdir()) == ["model.json"], "no temporary files left"


def test_cached_results_follow_the_content_not_the_folder(setup, tmp_path):
    _, path = setup
    cfg = _cfg(tmp_path, [path])
    evaluate(cfg)
    partial = tmp_path / "eval" / "partial" / "model.json"
    _marked(partial)
    assert evaluate(cfg)[0]["score"] == 123.0, "same content and settings: read back"

    _marked(partial)  # the same folder, the same weights, another target image (same file name)
    from PIL import Image

    target = tmp_path / "textures" / "target.jpg"
    Image.open(target).rotate(90).save(target)
    assert evaluate(cfg)[0]["score"] != 123.0, "another target: recomputed"

    _marked(partial)  # another loss recorded in the metadata
    export_model_folder(active_model(seed=1), Path(path), {**META, "loss": "gram"})
    assert evaluate(cfg)[0]["score"] != 123.0, "another loss: recomputed"

    _marked(partial)  # a replaced model in the same folder
    export_model_folder(active_model(seed=5), Path(path), {**META, "loss": "gram"})
    assert evaluate(cfg)[0]["score"] != 123.0, "other weights: recomputed"

    _marked(partial)
    assert evaluate(replace(cfg, divergence_bound=5.0))[0]["score"] != 123.0, "another setting: recomputed"


def test_two_models_with_one_label_are_refused(setup, tmp_path):
    _, path = setup
    other = str(export_model_folder(active_model(seed=2), tmp_path / "elsewhere" / "model", META).parent)
    with pytest.raises(ValueError, match="would both be reported as 'model'"):
        evaluate(_cfg(tmp_path, [path, other]))
    with pytest.raises(ValueError, match="would both be reported"):
        evaluate(_cfg(tmp_path, [path, path]))
    assert not (tmp_path / "eval").exists()
