"""The browser model format, version 1 (docs/model-format.md): write and read model folders.

One contract for both sides: the reader here enforces what the TypeScript loader (src/model/model.ts)
enforces, with the same limits (model.py's MODEL_LIMITS for the model, FILE_LIMITS here for the
file; tests/test_constants.py compares both with src/model/model.ts), and the exporter runs every
document it is about to write through that reader first, so no exporter writes a file the
loader refuses. NaN and infinity are never written (they are not JSON).
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import re
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import torch

from .atomic_file import write_atomic
from .images import png_bytes
from .model import FILTER_NAMES, LAPLACIAN_SPLITS, NCAConfig, NoiseNCA, check_finite_weights
from .tableaux import TABLEAUX

FORMAT_NAME = "noise-nca"
FORMAT_VERSION = 1
ENCODING = "base64-float32-le"
THUMBNAIL_SIZE = 64
# The TypeScript loader's caps on the file (src/model/model.ts MODEL_LIMITS and json-read.ts asString;
# tests/test_model_contract.py compares them). The byte caps are checked before a body is read.
FILE_LIMITS = {
    "max_json_chars": 16 * 1024 * 1024,  # model.json text; the largest legal model is about 1.5 MB
    "max_json_bytes": 16 * 1024 * 1024,  # model.json's UTF-8 bytes
    "max_onnx_bytes": 16 * 1024 * 1024,  # field.onnx; the largest legal model's is about 1.6 MB
    "max_thumbnail_bytes": 1024 * 1024,  # target.png, at most THUMBNAIL_SIZE px (a few KB)
    "max_manifest_bytes": 4 * 1024 * 1024,  # manifest.json, about 450 bytes a model
    "max_name_chars": 256,  # the display name
    "max_string_chars": 1024,  # any other string the loader reads (file paths, training fields)
}
# files.onnx_sha256: the SHA-256 of field.onnx, lowercase hex (the loader checks it before the graph).
ONNX_DIGEST = "onnx_sha256"
_DIGEST_RE = re.compile(r"[0-9a-f]{64}")
# A file reference (src/model/file-ref.ts): '/'-separated segments of URL-unreserved characters, no '.' or
# '..' segment, so it names a file inside the model folder and nothing a URL parser could reinterpret.
_SEGMENT_RE = re.compile(r"[A-Za-z0-9._~-]+")


class ModelFormatError(ValueError):
    pass


def encode_f32(t: torch.Tensor | np.ndarray) -> str:
    arr = t.detach().cpu().numpy() if torch.is_tensor(t) else np.asarray(t)
    return base64.b64encode(np.ascontiguousarray(arr, dtype="<f4").tobytes()).decode("ascii")


def decode_f32(data: str, shape: list[int], name: str) -> np.ndarray:
    try:
        raw = base64.b64decode(data, validate=True)
    except (ValueError, TypeError) as e:
        raise ModelFormatError(f"weights.{name}.data is not valid base64: {e}") from None
    expected = 4 * math.prod(shape)
    if len(raw) != expected:
        raise ModelFormatError(f"weights.{name}.data holds {len(raw)} bytes; shape {shape} needs {expected}")
    arr = np.frombuffer(raw, dtype="<f4").reshape(shape)
    if not np.isfinite(arr).all():
        raise ModelFormatError(f"weights.{name} contains non-finite values")
    return arr


def with_laplacian_split(model: NoiseNCA, split: str) -> NoiseNCA:
    """The same weights under another Laplacian split: the split is no parameter, so any model takes
    either (it matters only at dx != dy); nca-export --laplacian-split records an import's."""
    if split == model.config.laplacian_split:
        return model
    out = NoiseNCA(replace(model.config, laplacian_split=split)).to(model.w1.weight.device)
    out.load_state_dict(model.state_dict())
    return out


def _json_safe(value: object) -> object:
    """Metadata as JSON can hold it: tuples as lists, non-finite numbers as null (never bare NaN)."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def model_document(model: NoiseNCA, name: str, training: dict, files: dict | None = None) -> dict:
    cfg = model.config
    c, h = cfg.channels, cfg.hidden
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": name,
        "channels": c,
        "hidden": h,
        "filters": list(FILTER_NAMES),
        "laplacian_split": cfg.laplacian_split,
        "noise_level": cfg.noise_level,
        "weights": {
            "encoding": ENCODING,
            "w1": {"shape": [h, 4 * c], "data": encode_f32(model.w1.weight.reshape(h, 4 * c))},
            "b1": {"shape": [h], "data": encode_f32(model.w1.bias)},
            "w2": {"shape": [c, h], "data": encode_f32(model.w2.weight.reshape(c, h))},
        },
        "files": files or {},
        # The loader requires training.source: metadata without one says so.
        "training": _json_safe({"source": "unknown", **training, "created": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}),
    }


def model_text(doc: dict) -> str:
    """model.json's text, checked against the loader's contract: ModelFormatError, before anything
    is written, for a document the TypeScript loader would refuse."""
    try:
        text = json.dumps(doc, indent=1, allow_nan=False)
    except ValueError as e:  # a NaN or infinity that _json_safe could not turn into null (the model itself)
        raise ModelFormatError(f"the model holds a non-finite number, which JSON cannot carry: {e}") from None
    if len(text) > FILE_LIMITS["max_json_chars"]:
        raise ModelFormatError(f"model.json would be {len(text)} characters; the loader reads at most {FILE_LIMITS['max_json_chars']}")
    _check_bytes("model.json", len(text.encode("utf-8")), "max_json_bytes")
    files = doc.get("files") or {}
    if files.get("onnx") is not None and files.get(ONNX_DIGEST) is None:
        raise ModelFormatError(f"files.{ONNX_DIGEST} is missing: the loader refuses a field.onnx without its digest")
    load_model_document(json.loads(text))
    return text


def _check_bytes(what: str, size: int, limit: str) -> None:
    if size > FILE_LIMITS[limit]:
        raise ModelFormatError(f"{what} would be {size} bytes; the loader reads at most {FILE_LIMITS[limit]}")


def onnx_digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def export_model_folder(model: NoiseNCA, folder: str | Path, training: dict, target_rgb: torch.Tensor | None = None, name: str | None = None) -> Path:
    """Write model.json, field.onnx and (given a target) target.png into folder."""
    from .onnx_field import field_onnx_bytes

    folder = Path(folder)
    name = name or (folder.parent.name if folder.name == "export" else folder.name)
    try:
        cfg = model.config
        NCAConfig(cfg.channels, cfg.hidden, cfg.noise_level, cfg.laplacian_split)  # the model limits, checked again
        want = {"w1.weight": (cfg.hidden, 4 * cfg.channels, 1, 1), "w1.bias": (cfg.hidden,), "w2.weight": (cfg.channels, cfg.hidden, 1, 1)}
        got = {k: tuple(v.shape) for k, v in model.state_dict().items()}
        if got != want:
            raise ValueError(f"weights of shapes {got} do not fit channels {cfg.channels}, hidden {cfg.hidden}")
        check_finite_weights(model, "the model")
        onnx = field_onnx_bytes(model)
        _check_bytes("field.onnx", len(onnx), "max_onnx_bytes")
        png = None
        if target_rgb is not None:
            png = png_bytes(torch.nn.functional.interpolate(target_rgb, size=_thumb_size(target_rgb), mode="area")[0])
            _check_bytes("target.png", len(png), "max_thumbnail_bytes")
        files = {"onnx": "field.onnx", ONNX_DIGEST: onnx_digest(onnx), **({"thumbnail": "target.png"} if png is not None else {})}
        text = model_text(model_document(model, name, training, files))  # checked before anything is written
    except ValueError as e:
        raise ModelFormatError(f"refusing to write {folder / 'model.json'}, which the model loader would refuse: {e}") from None
    folder.mkdir(parents=True, exist_ok=True)
    # Each file whole or not at all (a full disk leaves the old one, or none), model.json last:
    # a folder with model.json is complete.
    write_atomic(folder / "field.onnx", onnx)
    if png is not None:
        write_atomic(folder / "target.png", png)
    write_atomic(folder / "model.json", text)
    return folder / "model.json"


def _thumb_size(rgb: torch.Tensor) -> tuple[int, int]:
    h, w = rgb.shape[-2:]
    s = min(1.0, THUMBNAIL_SIZE / max(h, w))
    return max(1, round(h * s)), max(1, round(w * s))


def _no_constant(name: str) -> float:
    raise json.JSONDecodeError(f"{name} is not JSON", name, 0)


def _require(doc: dict, key: str, kind: type | tuple[type, ...], where: str = "") -> object:
    if key not in doc:
        raise ModelFormatError(f"{where}{key} is missing")
    value = doc[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        raise ModelFormatError(f"{where}{key} has the wrong type {type(value).__name__}")
    return value


def load_model_document(doc: dict) -> tuple[NoiseNCA, dict]:
    """A NoiseNCA from a parsed model.json, with the same checks as the TypeScript loader."""
    if not isinstance(doc, dict):
        raise ModelFormatError("model file must hold a JSON object")
    if doc.get("format") != FORMAT_NAME:
        raise ModelFormatError(f"format must be {FORMAT_NAME!r}, got {doc.get('format')!r}")
    if doc.get("version") != FORMAT_VERSION:
        raise ModelFormatError(f"version {doc.get('version')!r} is not supported (this reader knows {FORMAT_VERSION})")
    name = _require(doc, "name", str)
    if len(name) > FILE_LIMITS["max_name_chars"]:
        raise ModelFormatError(f"name is {len(name)} characters; at most {FILE_LIMITS['max_name_chars']}")
    c = _require(doc, "channels", int)
    h = _require(doc, "hidden", int)
    if not 3 <= c <= 64:
        raise ModelFormatError(f"channels must be in [3, 64], got {c}")
    if not 1 <= h <= 1024:
        raise ModelFormatError(f"hidden must be in [1, 1024], got {h}")
    if doc.get("filters") != list(FILTER_NAMES):
        raise ModelFormatError(f"filters must be {list(FILTER_NAMES)}, got {doc.get('filters')!r}")
    # Optional: files written before the field existed use our split.
    split = doc.get("laplacian_split", "separable")
    if split not in LAPLACIAN_SPLITS:
        raise ModelFormatError(f"laplacian_split must be one of {list(LAPLACIAN_SPLITS)}, got {split!r}")
    noise = float(_require(doc, "noise_level", (int, float)))
    if not (math.isfinite(noise) and 0 < noise <= 100):
        raise ModelFormatError(f"noise_level must be in (0, 100], got {noise}")
    weights = _require(doc, "weights", dict)
    if weights.get("encoding") != ENCODING:
        raise ModelFormatError(f"weights.encoding must be {ENCODING!r}, got {weights.get('encoding')!r}")
    arrays = {}
    for key, shape in (("w1", [h, 4 * c]), ("b1", [h]), ("w2", [c, h])):
        entry = _require(weights, key, dict, "weights.")
        if entry.get("shape") != shape:
            raise ModelFormatError(f"weights.{key}.shape must be {shape}, got {entry.get('shape')!r}")
        arrays[key] = torch.from_numpy(decode_f32(str(_require(entry, "data", str, f"weights.{key}.")), shape, key).copy())
    _check_files(doc.get("files"))
    if doc.get("training") is not None:
        _check_training(doc["training"])
    model = NoiseNCA(NCAConfig(c, h, noise, split))
    with torch.no_grad():
        model.w1.weight.copy_(arrays["w1"].view(h, 4 * c, 1, 1))
        model.w1.bias.copy_(arrays["b1"])
        model.w2.weight.copy_(arrays["w2"].view(c, h, 1, 1))
    return model, doc.get("training") or {}


def _string(value: object, where: str, limit: int = FILE_LIMITS["max_string_chars"]) -> str:
    if not isinstance(value, str):
        raise ModelFormatError(f"{where} has the wrong type {type(value).__name__}")
    if len(value) > limit:
        raise ModelFormatError(f"{where} is {len(value)} characters; at most {limit}")
    return value


def check_file_ref(ref: str, where: str) -> str:
    """A file reference as the loader accepts it (src/model/file-ref.ts): relative, inside its folder."""
    _string(ref, where)
    if not ref or any(not _SEGMENT_RE.fullmatch(seg) or seg in (".", "..") for seg in ref.split("/")):
        raise ModelFormatError(
            f"{where} must be a relative path of '/'-separated names of letters, digits and . _ ~ - (no '.' or '..' segment), got {ref!r}"
        )
    return ref


def _check_files(files: object) -> None:
    """files.onnx / files.thumbnail: relative paths inside the model folder, as the loader wants;
    files.onnx_sha256 the onnx file's digest."""
    if files is None:
        return
    if not isinstance(files, dict):
        raise ModelFormatError(f"files has the wrong type {type(files).__name__}")
    for key in ("onnx", "thumbnail"):
        if files.get(key) is not None:
            check_file_ref(files[key], f"files.{key}")
    digest = files.get(ONNX_DIGEST)
    if digest is not None:
        if not isinstance(digest, str) or not _DIGEST_RE.fullmatch(digest):
            raise ModelFormatError(f"files.{ONNX_DIGEST} must be 64 lowercase hex digits, got {digest!r}")
        if files.get("onnx") is None:
            raise ModelFormatError(f"files.{ONNX_DIGEST} is given without files.onnx")


def _check_training(t: object) -> None:
    """The training metadata as the loader reads it: source a string; texture, solver strings or
    null; dt a finite number; iterations, final_loss finite numbers or null."""
    if not isinstance(t, dict):
        raise ModelFormatError(f"training has the wrong type {type(t).__name__}")
    _string(t.get("source"), "training.source")
    for key in ("texture", "solver"):
        if t.get(key) is not None:
            _string(t[key], f"training.{key}")
    # The demo runs a model with its training solver: a name it does not know is an error, not Euler.
    if t.get("solver") is not None and t["solver"] not in TABLEAUX:
        raise ModelFormatError(f"training.solver must be one of {list(TABLEAUX)}, got {t['solver']!r}")
    for key in ("dt", "iterations", "final_loss"):
        if key not in t or (t[key] is None and key != "dt"):
            continue
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelFormatError(f"training.{key} must be a finite number{'' if key == 'dt' else ' or null'}, got {v!r}")


def load_model_file(path: str | Path) -> tuple[NoiseNCA, dict]:
    p = Path(path)
    if p.is_dir():
        p = p / "model.json"
    cap = FILE_LIMITS["max_json_chars"]
    try:
        if p.stat().st_size > FILE_LIMITS["max_json_bytes"]:
            raise ModelFormatError(f"model file {p} is {p.stat().st_size} bytes; the loader reads at most {FILE_LIMITS['max_json_bytes']}")
        if p.stat().st_size > 4 * cap:  # before reading: at most 4 bytes per character
            raise ModelFormatError(f"model file {p} is {p.stat().st_size} bytes; the loader reads at most {cap} characters")
        text = p.read_text(encoding="utf-8")
        if len(text) > cap:
            raise ModelFormatError(f"model file {p} is {len(text)} characters; the loader reads at most {cap}")
        doc = json.loads(text, parse_constant=_no_constant)
    except FileNotFoundError:
        raise ModelFormatError(f"model file {p} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ModelFormatError(f"model file {p} is not valid JSON: {e}") from None
    try:
        return load_model_document(doc)
    except ModelFormatError as e:
        raise ModelFormatError(f"{p}: {e}") from None

