"""Bring a model folder written by an older nca-export up to the current format (docs/model-format.md,
"Versioning"), without retraining: model.json's weights are the one source of truth, and field.onnx is
a deterministic function of them (onnx_field.py), so every step either checks a file against the
weights or rebuilds it from them. Two changes came within version 1:

- files.onnx_sha256: recorded when field.onnx is exactly the current graph of the weights;
- the angle input of field.onnx: a field.onnx that is exactly the pre-angle graph of the
  weights (or is a pre-angle graph and matches the digest model.json records, which binds it to
  these weights) is rebuilt with the angle input, and its digest updated.

Anything else (a stale, edited or foreign field.onnx) is refused, never blessed. Idempotent: a
current folder is not touched. Files are replaced atomically, field.onnx first: a run interrupted
between the two leaves the new field.onnx with the old digest, which the next run corrects (the file
is then exactly the current graph of the weights).
"""

from __future__ import annotations

import json
from pathlib import Path

import onnx

from .atomic_file import write_atomic
from .model import NoiseNCA
from .model_format import FILE_LIMITS, ONNX_DIGEST, ModelFormatError, _no_constant, check_file_ref, load_model_file, model_text, onnx_digest
from .onnx_field import build_field_graph, field_onnx_bytes

CURRENT = "current"
DIGEST_ADDED = "digest added"
DIGEST_CORRECTED = "digest corrected"
REBUILT = "rebuilt with the angle input"
NO_ONNX = "no onnx"


def migrate_model_folder(folder: str | Path) -> str:
    """Migrates one model folder; returns what was done (CURRENT: nothing written, DIGEST_ADDED,
    DIGEST_CORRECTED, REBUILT, NO_ONNX). ModelFormatError for a folder that cannot be migrated."""
    folder = Path(folder)
    path = folder / "model.json"
    model, _ = load_model_file(path)  # the loader's checks, size caps included
    doc = json.loads(path.read_text(encoding="utf-8"), parse_constant=_no_constant)  # kept whole, to rewrite its digest
    files = doc.get("files") or {}
    if files.get("onnx") is None:
        return NO_ONNX
    onnx_path = folder / check_file_ref(files["onnx"], "files.onnx")
    if onnx_path.stat().st_size > FILE_LIMITS["max_onnx_bytes"]:
        raise ModelFormatError(f"{onnx_path} is {onnx_path.stat().st_size} bytes; the loader reads at most {FILE_LIMITS['max_onnx_bytes']}")
    data = onnx_path.read_bytes()
    current = field_onnx_bytes(model)
    recorded = files.get(ONNX_DIGEST)
    if data == current:
        if recorded == onnx_digest(data):
            return CURRENT
        _write_digest(path, doc, onnx_digest(data))
        return DIGEST_ADDED if recorded is None else DIGEST_CORRECTED
    if data == field_onnx_bytes(model, angle_input=False) or (recorded == onnx_digest(data) and is_pre_angle_graph(data, model)):
        write_atomic(onnx_path, current)
        _write_digest(path, doc, onnx_digest(current))
        return REBUILT
    raise ModelFormatError(
        f"{onnx_path} is neither the field graph of {path}'s weights nor their graph before the angle input; "
        f"re-export the model (nca-export {folder} --out {folder})"
    )


def is_pre_angle_graph(data: bytes, model: NoiseNCA) -> bool:
    """Whether data is a field graph of before the angle input: its inputs and nodes exactly those
    build_field_graph(angle_input=False) gives (initializer values aside, which the caller binds)."""
    try:
        graph = onnx.load_from_string(data).graph
    except Exception:  # noqa: BLE001 - any undecodable protobuf is simply not such a graph
        return False
    want = build_field_graph(model, angle_input=False).graph
    return [i.SerializeToString() for i in graph.input] == [i.SerializeToString() for i in want.input] and [
        n.SerializeToString() for n in graph.node
    ] == [n.SerializeToString() for n in want.node]


def _write_digest(path: Path, doc: dict, digest: str) -> None:
    files = doc["files"]
    rest = {k: v for k, v in files.items() if k not in ("onnx", ONNX_DIGEST)}
    doc["files"] = {"onnx": files["onnx"], ONNX_DIGEST: digest, **rest}
    write_atomic(path, model_text(doc).encode("utf-8"))  # checked against the loader's contract first
