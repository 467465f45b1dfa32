import base64
import copy
import json
import subprocess
import sys

import numpy as np
import onnxruntime as ort
import pytest
import torch

from nca_lab.checkpoint_import import CheckpointError, load_any_model, model_from_state_dict
from nca_lab.manifest import update_manifest
from nca_lab.model_format import ModelFormatError, load_model_document, load_model_file, model_document, with_laplacian_split
from nca_lab.onnx_field import field_onnx_bytes, write_field_onnx
from conftest import REPO, active_model


def test_model_json_round_trip(tmp_path):
    m = active_model()
    doc = model_document(m, "x", {"solver": "rk4"})
    back, meta = load_model_document(json.loads(json.dumps(doc)))
    assert meta["solver"] == "rk4"
    assert all(torch.equal(a, b) for a, b in zip(m.state_dict().values(), back.state_dict().values()))


def test_laplacian_split_round_trips_and_defaults_to_separable():
    m = with_laplacian_split(active_model(), "noise-nca")
    doc = json.loads(json.dumps(model_document(m, "x", {})))
    assert doc["laplacian_split"] == "noise-nca"
    assert load_model_document(doc)[0].config.laplacian_split == "noise-nca"
    del doc["laplacian_split"]  # files written before the field existed
    assert load_model_document(doc)[0].config.laplacian_split == "separable"
    assert model_document(active_model(), "x", {})["laplacian_split"] == "separable"


@pytest.mark.parametrize(
    "mutate,match",
    [
        (lambda d: d.update(version=2), "version 2 is not supported"),
        (lambda d: d.update(format="other"), "format must be"),
        (lambda d: d.update(channels=65), "channels must be in"),
        (lambda d: d.update(hidden="96"), "hidden has the wrong type"),
        (lambda d: d["weights"]["w1"].update(shape=[96, 47]), r"weights.w1.shape must be \[96, 48\]"),
        (lambda d: d["weights"]["b1"].update(data=d["weights"]["b1"]["data"][:-8]), "weights.b1.data"),
        (lambda d: d["weights"]["w2"].update(data="!!!"), "weights.w2.data is not valid base64"),
        (lambda d: d["weights"]["b1"].update(data=base64.b64encode(np.full(96, np.nan, "<f4").tobytes()).decode()), "non-finite"),
        (lambda d: d.pop("noise_level"), "noise_level is missing"),
        (lambda d: d["weights"].update(encoding="float16"), "weights.encoding"),
        (lambda d: d.update(laplacian_split="official"), "laplacian_split must be one of"),
        (lambda d: d.update(laplacian_split=None), "laplacian_split must be one of"),
    ],
)
def test_bad_model_documents_name_the_field(mutate, match):
    doc = copy.deepcopy(model_document(active_model(), "x", {}))
    mutate(doc)
    with pytest.raises(ModelFormatError, match=match):
        load_model_document(doc)


def test_malformed_model_file(tmp_path):
    p = tmp_path / "model.json"
    p.write_text("{not json")
    with pytest.raises(ModelFormatError, match="not valid JSON"):
        load_model_file(p)


@pytest.mark.parametrize(
    "spacing,split,angle",
    [
        ("unit", "separable", None), ("scalar", "separable", None), ("map", "separable", None), ("map_and_scalar", "separable", None),
        ("scalar", "noise-nca", None), ("map", "noise-nca", None),
        ("unit", "separable", 0.7), ("scalar", "separable", -2.4), ("unit", "separable", "map"), ("map", "separable", "map"),
        ("map_and_scalar", "noise-nca", "map"), ("map", "separable", 1.1), ("scalar", "separable", "batch map"),
    ],
)  # fmt: skip
def test_onnx_field_matches_pytorch(tmp_path, spacing, split, angle):
    """field.onnx (run by onnxruntime) is model.field, for scalar and per-pixel spacings and angles
    (None: the angle input at 0, which must give what the pre-angle graph gave, bit for bit)."""
    m = with_laplacian_split(active_model(), split)
    write_field_onnx(m, tmp_path / "f.onnx")
    sess = ort.InferenceSession(str(tmp_path / "f.onnx"))
    s = m.seed(11, 2, 20, 28)
    if spacing.startswith("map"):
        dx = torch.rand(1, 1, 20, 28) + 0.5
        dy = torch.rand(1, 1, 20, 28) + 0.5 if spacing == "map" else torch.full((1, 1, 1, 1), 1.3)
    else:
        v = (1.0, 1.0) if spacing == "unit" else (0.7, 1.6)
        dx, dy = torch.full((1, 1, 1, 1), v[0]), torch.full((1, 1, 1, 1), v[1])
    gen = torch.Generator().manual_seed(5)
    if angle in ("map", "batch map"):
        ang = torch.rand(2 if angle == "batch map" else 1, 1, 20, 28, generator=gen) * 7 - 3.5
    else:
        ang = torch.full((1, 1, 1, 1), angle or 0.0)
    feeds = {"state": s.numpy(), "inv_dx": (1 / dx).numpy(), "inv_dy": (1 / dy).numpy(), "angle": ang.numpy()}
    out = sess.run(["ds"], feeds)[0]
    with torch.no_grad():
        maps = spacing.startswith("map")
        ref = m.field(s, dx if maps else float(dx), dy.expand(1, 1, 20, 28) if maps else float(dy), ang if isinstance(angle, str) else float(ang))
    assert np.abs(out - ref.numpy()).max() < 1e-5
    if angle is None:  # at angle 0 the graph computes what the one before the angle input did
        old = ort.InferenceSession(field_onnx_bytes(m, angle_input=False))
        del feeds["angle"]
        assert np.array_equal(old.run(["ds"], feeds)[0], out)


def official_state_dict(channels=12, hidden=96):
    """What the official Noise-NCA code saves: torch.save(model.state_dict()) of 1x1 convs."""
    torch.manual_seed(3)
    w1 = torch.nn.Conv2d(4 * channels, hidden, 1)
    w2 = torch.nn.Conv2d(hidden, channels, 1, bias=False)
    return {"w1.weight": w1.weight.data, "w1.bias": w1.bias.data, "w2.weight": w2.weight.data * 0.1}


def test_import_noise_nca_checkpoint(tmp_path):
    path = tmp_path / "bubbly.pth"
    torch.save(official_state_dict(), path)
    model, meta = load_any_model(path, noise_level=0.5)
    assert meta["source"] == "import" and model.config.noise_level == 0.5
    assert torch.equal(model.w2.weight, official_state_dict()["w2.weight"])
    with pytest.raises(CheckpointError, match="--noise-level"):
        load_any_model(path)
    small = tmp_path / "c8.pth"
    torch.save(official_state_dict(8, 32), small)
    assert load_any_model(small, 1.0)[0].config.channels == 8


def test_import_rejects_bad_checkpoints(tmp_path):
    sd = official_state_dict()
    with pytest.raises(CheckpointError, match="lacks w2.weight"):
        model_from_state_dict({k: v for k, v in sd.items() if k != "w2.weight"}, 1.0)
    with pytest.raises(CheckpointError, match="inconsistent shapes"):
        model_from_state_dict({**sd, "w1.bias": torch.zeros(7)}, 1.0)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="not a readable PyTorch checkpoint"):
        load_any_model(junk, 1.0)


def _run(module, *args):
    return subprocess.run([sys.executable, "-c", f"from nca_lab.cli.{module} import main; main()", *args], capture_output=True, text=True)


def test_export_and_eval_commands_take_a_noise_nca_checkpoint(tmp_path, textures_dir):
    ckpt = tmp_path / "official.pth"
    torch.save(official_state_dict(), ckpt)
    out = tmp_path / "models" / "bubbly-import"
    r = _run("export", str(ckpt), "--out", str(out), "--noise-level", "1.0", "--texture", str(textures_dir / "bubbly_0101.jpg"), "--manifest", str(tmp_path / "models/manifest.json"),
             "--laplacian-split", "noise-nca")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "model.json").read_text())
    assert doc["training"]["source"] == "import" and doc["training"]["texture"] == "bubbly_0101.jpg"
    assert doc["laplacian_split"] == "noise-nca" and load_model_file(out)[0].config.laplacian_split == "noise-nca"
    manifest = json.loads((tmp_path / "models/manifest.json").read_text())
    assert manifest["models"][0] == {**manifest["models"][0], "id": "bubbly-import", "path": "bubbly-import/model.json", "thumbnail": "bubbly-import/target.png"}
    r = _run("evaluate", str(ckpt), "--noise-level", "1.0", "--texture", "bubbly_0101.jpg", "--textures-dir", str(textures_dir), "--out", str(tmp_path / "ev"),
             "--solvers", "euler", "--dts", "1.0", "--horizon", "2", "--window", "1", "--loss-every", "1", "--runs", "1", "--size", "32", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert len(json.loads((tmp_path / "ev/results.json").read_text())) == 1
    r = _run("export", str(ckpt), "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "--noise-level" in r.stderr


def test_manifest_replaces_by_id(tmp_path):
    from nca_lab.model_format import export_model_folder

    for loss in (2.0, 1.0):
        mj = export_model_folder(active_model(), tmp_path / "a", {"solver": "rk4", "dt": 1.0, "final_loss": loss})
        update_manifest(tmp_path / "manifest.json", mj)
    models = json.loads((tmp_path / "manifest.json").read_text())["models"]
    assert len(models) == 1 and models[0]["final_loss"] == 1.0


def test_committed_fixtures_are_what_the_generator_writes(tmp_path):
    """The fixtures in tests/fixtures are regenerated bit for bit (so they are PyTorch's output)."""
    from nca_lab.fixtures import write_fixtures

    write_fixtures(tmp_path)
    for rel in ("tableaux.json", "noise_vectors.json", "alignment.json"):
        assert json.loads((tmp_path / rel).read_text()) == json.loads((REPO / "tests/fixtures" / rel).read_text()), rel
    for folder, split in (("golden", "separable"), ("golden-noise-nca", "noise-nca")):
        assert json.loads((REPO / "tests/fixtures" / folder / "model.json").read_text())["laplacian_split"] == split
        new, old = (json.loads((d / folder / "golden.json").read_text()) for d in (tmp_path, REPO / "tests/fixtures"))
        assert new["initial"] == old["initial"] and len(new["cases"]) == len(old["cases"])
        for a, b in zip(new["cases"], old["cases"]):
            x, y = (np.frombuffer(base64.b64decode(c["state"]), "<f4") for c in (a, b))
            assert (a["solver"], a["dt"], a["dx"], a["dy"], a.get("angle")) == (b["solver"], b["dt"], b["dx"], b["dy"], b.get("angle"))
            assert np.abs(x - y).max() < 1e-5
    new, old = (json.loads((d / "golden-blend" / "golden.json").read_text()) for d in (tmp_path, REPO / "tests/fixtures"))
    assert new["initial"] == old["initial"] and new["field_half"] == old["field_half"] and len(new["cases"]) == len(old["cases"])
    for a, b in zip(new["cases"], old["cases"]):
        x, y = (np.frombuffer(base64.b64decode(c["state"]), "<f4") for c in (a, b))
        assert {k: v for k, v in a.items() if k != "state"} == {k: v for k, v in b.items() if k != "state"}
        assert np.abs(x - y).max() < 1e-5
