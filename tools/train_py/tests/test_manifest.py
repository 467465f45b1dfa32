"""update_manifest: the entries the demo's picker groups (texture, image size, noise level) and labels."""

import json

from nca_lab.manifest import group_key, update_manifest


def _model_folder(root, model_id, solver, image_size=64, noise_level=0.15, texture="bubbly_0101.jpg", thumbnail=True):
    folder = root / model_id
    folder.mkdir(parents=True)
    training = {"texture": texture, "solver": solver, "dt": 1.0, "iterations": 1000, "final_loss": 0.5, "image_size": image_size}
    files = {"onnx": "field.onnx", **({"thumbnail": "target.png"} if thumbnail else {})}
    doc = {"format": "noise-nca", "version": 1, "name": model_id, "noise_level": noise_level, "files": files, "training": training}
    (folder / "model.json").write_text(json.dumps(doc))
    return folder / "model.json"


def test_entry_carries_image_size_noise_level_and_group(tmp_path):
    manifest = tmp_path / "models/manifest.json"
    entry = update_manifest(manifest, _model_folder(tmp_path / "models", "bubbly_0101-heun-64px", "heun"))
    assert entry == {
        "id": "bubbly_0101-heun-64px",
        "path": "bubbly_0101-heun-64px/model.json",
        "name": "bubbly_0101-heun-64px",
        "texture": "bubbly_0101.jpg",
        "group": "bubbly_0101 · 64 px · noise 0.15",
        "image_size": 64,
        "noise_level": 0.15,
        "solver": "heun",
        "dt": 1.0,
        "iterations": 1000,
        "final_loss": 0.5,
        "thumbnail": "bubbly_0101-heun-64px/target.png",
    }
    assert json.loads(manifest.read_text()) == {"version": 1, "models": [entry]}
    assert [p.name for p in manifest.parent.iterdir() if p.name.endswith(".tmp")] == []


def test_solvers_of_one_texture_share_a_group_and_sizes_or_noise_levels_do_not(tmp_path):
    manifest = tmp_path / "manifest.json"
    for model_id, solver, size, noise in [
        ("bubbly_0101-rk4-64px", "rk4", 64, 0.15),
        ("bubbly_0101-euler-64px", "euler", 64, 0.15),
        ("bubbly_0101-rk4", "rk4", 128, 1.0),
        ("bubbly_0101-rk4-64px-n1", "rk4", 64, 1.0),
    ]:
        update_manifest(manifest, _model_folder(tmp_path, model_id, solver, size, noise))
    models = json.loads(manifest.read_text())["models"]
    assert [m["id"] for m in models] == sorted(m["id"] for m in models)
    groups = {m["id"]: m["group"] for m in models}
    assert groups["bubbly_0101-rk4-64px"] == groups["bubbly_0101-euler-64px"] == "bubbly_0101 · 64 px · noise 0.15"
    assert groups["bubbly_0101-rk4"] == "bubbly_0101 · 128 px · noise 1"
    assert groups["bubbly_0101-rk4-64px-n1"] == "bubbly_0101 · 64 px · noise 1"


def test_replacing_an_entry_keeps_the_others(tmp_path):
    manifest = tmp_path / "manifest.json"
    a = _model_folder(tmp_path, "a", "euler")
    update_manifest(manifest, a)
    update_manifest(manifest, _model_folder(tmp_path, "b", "rk4"))
    update_manifest(manifest, a)
    assert [m["id"] for m in json.loads(manifest.read_text())["models"]] == ["a", "b"]


def test_group_key_without_texture_size_or_noise_falls_back_to_the_folder_name():
    assert group_key(None, None, None, "imported") == "imported"
    assert group_key("flames.png", 128, None, "x") == "flames · 128 px"
    assert group_key(None, None, 0.5, "x") == "x · noise 0.5"


def test_model_without_thumbnail_or_training_metadata(tmp_path):
    mj = _model_folder(tmp_path, "bare", "euler", thumbnail=False)
    doc = json.loads(mj.read_text())
    del doc["training"]
    mj.write_text(json.dumps(doc))
    entry = update_manifest(tmp_path / "manifest.json", mj)
    assert entry["thumbnail"] is None and entry["image_size"] is None and entry["solver"] is None
    assert entry["group"] == "bare · noise 0.15"
