"""public/models/manifest.json: the list of bundled models the demo page reads."""

from __future__ import annotations

import json
import os
from pathlib import Path

MANIFEST_VERSION = 1


def group_key(texture: str | None, image_size: int | None, noise_level: float | None, fallback: str) -> str:
    """The picker's card of a model: models of one texture, size and noise level differ only in
    their training solver (e.g. "bubbly_0101 · 64 px · noise 0.15")."""
    parts = [Path(texture).stem if texture else fallback]
    if image_size is not None:
        parts.append(f"{image_size} px")
    if noise_level is not None:
        parts.append(f"noise {noise_level:g}")
    return " · ".join(parts)


def manifest_entry(manifest: Path, model_json: Path) -> dict:
    """The manifest's entry for one exported model folder (paths relative to the manifest)."""
    doc = json.loads(model_json.read_text())
    training = doc.get("training") or {}
    folder = model_json.parent
    rel = Path(os.path.relpath(folder, manifest.parent)).as_posix()
    texture = training.get("texture")
    image_size = training.get("image_size")
    noise_level = doc.get("noise_level")
    return {
        "id": folder.name,
        "path": f"{rel}/model.json",
        "name": doc.get("name", folder.name),
        "texture": texture,
        "group": group_key(texture, image_size, noise_level, folder.name),
        "image_size": image_size,
        "noise_level": noise_level,
        "solver": training.get("solver"),
        "dt": training.get("dt"),
        "iterations": training.get("iterations"),
        "final_loss": training.get("final_loss"),
        "thumbnail": f"{rel}/{doc['files']['thumbnail']}" if "thumbnail" in doc.get("files", {}) else None,
    }


def read_manifest(manifest: Path) -> dict:
    """The manifest's document (an empty one where the file does not exist yet); ValueError, naming
    the file, for anything that is not a manifest, so it is never replaced by a partial one."""
    if not manifest.exists():
        return {"version": MANIFEST_VERSION, "models": []}
    if not manifest.is_file():
        raise ValueError(f"manifest {manifest} is not a file")
    try:
        doc = json.loads(manifest.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"manifest {manifest} is not valid JSON: {e}") from None
    if not isinstance(doc, dict) or doc.get("version") != MANIFEST_VERSION:
        raise ValueError(f"manifest {manifest} is not a version {MANIFEST_VERSION} manifest (an object with \"version\": {MANIFEST_VERSION})")
    models = doc.get("models")
    if not isinstance(models, list) or not all(isinstance(m, dict) and isinstance(m.get("id"), str) for m in models):
        raise ValueError(f"manifest {manifest} has no \"models\" list of entries with an \"id\"")
    return doc


def update_manifest(manifest: Path, model_json: Path) -> dict:
    """Add (or replace, by id) the entry for one exported model folder. The file is replaced
    atomically, so a page never reads half of it (writers serialise with a lock: train-models.sh)."""
    current = read_manifest(manifest)
    entry = manifest_entry(manifest, model_json)
    current["models"] = sorted([m for m in current["models"] if m["id"] != entry["id"]] + [entry], key=lambda m: m["id"])
    manifest.parent.mkdir(parents=True, exist_ok=True)
    tmp = manifest.with_name(f".{manifest.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(current, indent=2, allow_nan=False) + "\n")  # never a bare NaN: the demo's JSON.parse refuses it
    os.replace(tmp, manifest)
    return entry
