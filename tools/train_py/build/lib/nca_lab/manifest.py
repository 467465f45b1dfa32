"""public/models/manifest.json: the list of bundled models the demo page reads."""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path

from .atomic_file import write_atomic

MANIFEST_VERSION = 1


def _file_ref(ref: str, where: str) -> str:
    """A path the demo resolves (src/model/file-ref.ts): relative to the manifest, inside its folder."""
    from .model_format import ModelFormatError, check_file_ref

    try:
        return check_file_ref(ref, where)
    except ModelFormatError as e:
        raise ValueError(f"{e}: the demo refuses it (put the manifest in a folder above the model folders)") from None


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
    thumbnail = doc.get("files", {}).get("thumbnail")
    return {
        "id": folder.name,
        "path": _file_ref(f"{rel}/model.json", "path"),
        "name": doc.get("name", folder.name),
        "texture": texture,
        "group": group_key(texture, image_size, noise_level, folder.name),
        "image_size": image_size,
        "noise_level": noise_level,
        "solver": training.get("solver"),
        "dt": training.get("dt"),
        "iterations": training.get("iterations"),
        "final_loss": training.get("final_loss"),
        "thumbnail": _file_ref(f"{rel}/{thumbnail}", "thumbnail") if thumbnail else None,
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
    """Add (or replace, by id) the entry for one exported model folder. The read, the merge and
    the write happen under an flock beside the manifest, so exports run at once each add their
    entry (none is lost to another's write), and the file is replaced atomically, so a page never
    reads half of it."""
    manifest.parent.mkdir(parents=True, exist_ok=True)
    # Its own lock file: train-models.sh holds an flock on .manifest.lock around the whole
    # command, and a second flock on that file from inside it would wait for itself.
    fd = os.open(manifest.parent / f".{manifest.name}.merge-lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        return _merge_entry(manifest, model_json)
    finally:
        os.close(fd)


def _merge_entry(manifest: Path, model_json: Path) -> dict:
    from .model_format import FILE_LIMITS  # torch-heavy: only when a manifest is written

    current = read_manifest(manifest)
    entry = manifest_entry(manifest, model_json)
    current["models"] = sorted([m for m in current["models"] if m["id"] != entry["id"]] + [entry], key=lambda m: m["id"])
    manifest.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(current, indent=2, allow_nan=False) + "\n"  # never a bare NaN: the demo's JSON.parse refuses it
    if len(text.encode("utf-8")) > FILE_LIMITS["max_manifest_bytes"]:
        raise ValueError(f"manifest {manifest} would be {len(text.encode('utf-8'))} bytes; the demo reads at most {FILE_LIMITS['max_manifest_bytes']}")
    write_atomic(manifest, text)
    return entry
