"""The browser model format, version 1 (docs/model-format.md): write and read model folders."""

from __future__ import annotations

import base64
import json
import math
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import torch

from .images import save_rgb
from .model import FILTER_NAMES, LAPLACIAN_SPLITS, NCAConfig, NoiseNCA

FORMAT_NAME = "noise-nca"
FORMAT_VERSION = 1
ENCODING = "base64-float32-le"
THUMBNAIL_SIZE = 64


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
        "training": {**training, "created": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")},
    }


def export_model_folder(model: NoiseNCA, folder: str | Path, training: dict, target_rgb: torch.Tensor | None = None, name: str | None = None) -> Path:
    """Write model.json, field.onnx and (given a target) target.png into folder."""
    from .onnx_field import write_field_onnx

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = {"onnx": "field.onnx"}
    write_field_onnx(model, folder / "field.onnx")
    if target_rgb is not None:
        thumb = torch.nn.functional.interpolate(target_rgb, size=_thumb_size(target_rgb), mode="area")
        save_rgb(thumb[0], folder / "target.png")
        files["thumbnail"] = "target.png"
    doc = model_document(model, name or (folder.parent.name if folder.name == "export" else folder.name), training, files)
    (folder / "model.json").write_text(json.dumps(doc, indent=1))
    return folder / "model.json"


def _thumb_size(rgb: torch.Tensor) -> tuple[int, int]:
    h, w = rgb.shape[-2:]
    s = min(1.0, THUMBNAIL_SIZE / max(h, w))
    return max(1, round(h * s)), max(1, round(w * s))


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
    model = NoiseNCA(NCAConfig(c, h, noise, split))
    with torch.no_grad():
        model.w1.weight.copy_(arrays["w1"].view(h, 4 * c, 1, 1))
        model.w1.bias.copy_(arrays["b1"])
        model.w2.weight.copy_(arrays["w2"].view(c, h, 1, 1))
    return model, doc.get("training") or {}


def load_model_file(path: str | Path) -> tuple[NoiseNCA, dict]:
    p = Path(path)
    if p.is_dir():
        p = p / "model.json"
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise ModelFormatError(f"model file {p} does not exist") from None
    except json.JSONDecodeError as e:
        raise ModelFormatError(f"model file {p} is not valid JSON: {e}") from None
    try:
        return load_model_document(doc)
    except ModelFormatError as e:
        raise ModelFormatError(f"{p}: {e}") from None
