"""public/models/manifest.json: the list of bundled models the demo page reads."""

from __future__ import annotations

import json
import os
from pathlib import Path

MANIFEST_VERSION = 1


def update_manifest(manifest: Path, model_json: Path) -> dict:
    """Add (or replace, by id) the entry for one exported model folder."""
    doc = json.loads(model_json.read_text())
    training = doc.get("training") or {}
    folder = model_json.parent
    rel = Path(os.path.relpath(folder, manifest.parent)).as_posix()
    entry = {
        "id": folder.name,
        "path": f"{rel}/model.json",
        "name": doc.get("name", folder.name),
        "texture": training.get("texture"),
        "solver": training.get("solver"),
        "dt": training.get("dt"),
        "iterations": training.get("iterations"),
        "final_loss": training.get("final_loss"),
        "thumbnail": f"{rel}/{doc['files']['thumbnail']}" if "thumbnail" in doc.get("files", {}) else None,
    }
    current = json.loads(manifest.read_text()) if manifest.exists() else {"version": MANIFEST_VERSION, "models": []}
    current["models"] = sorted([m for m in current["models"] if m["id"] != entry["id"]] + [entry], key=lambda m: m["id"])
    manifest.parent.mkdir(parents=True, exist_ok=True)
    manifest.write_text(json.dumps(current, indent=2) + "\n")
    return entry
