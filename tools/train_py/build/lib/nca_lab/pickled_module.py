"""Reading the seed paper notebook's ``torch.save(model)`` files without running code from them.

Such a file pickles a whole module: an instance of the notebook's own ``__main__.NoiseNCA``
class, holding two Conv2d submodules ``w1`` (4*C -> hidden, bias) and ``w2`` (hidden -> C, no
bias) and a ``noise_level`` tensor. ``torch.load(weights_only=True)`` refuses it (it names
classes), and a full unpickle (weights_only off) would import and call whatever it names. So we
unpickle data.pkl from the zip ourselves with an unpickler that resolves only a fixed table of
globals: the module classes become inert stand-ins that just collect their attributes, tensors
are rebuilt from the archive's raw bytes with public torch calls, and any other global is refused
by name before anything is called.
"""

from __future__ import annotations

import collections
import io
import pickle
import zipfile
from pathlib import Path

import torch

from .safe_load import CheckpointError, UnsafeCheckpointError, map_device

NOTEBOOK_CLASS = "__main__.NoiseNCA"


class _StandIn:
    """An attribute bag in place of a pickled class: NEWOBJ makes one, BUILD fills its __dict__."""

    pickled_as = ""


def _stand_in(qualified: str) -> type:
    return type(qualified.rsplit(".", 1)[1], (_StandIn,), {"pickled_as": qualified})


_MODULE_CLASSES = {
    name: _stand_in(name)
    for name in (NOTEBOOK_CLASS, "torch.nn.modules.conv.Conv2d", "torch.nn.modules.module.Module")
}

# Storage classes name the element type of a tensor's bytes.
_STORAGE_DTYPES = {
    "FloatStorage": torch.float32,
    "DoubleStorage": torch.float64,
    "HalfStorage": torch.float16,
    "BFloat16Storage": torch.bfloat16,
    "LongStorage": torch.int64,
    "IntStorage": torch.int32,
    "ByteStorage": torch.uint8,
    "BoolStorage": torch.bool,
}


class _Storage:
    def __init__(self, dtype: torch.dtype):
        self.dtype = dtype


def _rebuild_tensor(storage, offset, size, stride, requires_grad=False, hooks=None, metadata=None) -> torch.Tensor:
    dtype, data = storage
    flat = torch.frombuffer(bytearray(data), dtype=dtype) if data else torch.empty(0, dtype=dtype)
    return flat.as_strided(tuple(size), tuple(stride), offset).clone()


def _rebuild_parameter(data, requires_grad=False, hooks=None, state=None) -> torch.Tensor:
    return data  # a Parameter's payload is its tensor; gradients and hooks do not matter here


_FUNCTIONS = {
    "torch._utils._rebuild_tensor_v2": _rebuild_tensor,
    "torch._utils._rebuild_parameter": _rebuild_parameter,
    "torch._utils._rebuild_parameter_with_state": _rebuild_parameter,
    "collections.OrderedDict": collections.OrderedDict,
    "builtins.set": set,  # Module._non_persistent_buffers_set
    "__builtin__.set": set,  # the same, as protocol 2 names it
}


class _RestrictedUnpickler(pickle.Unpickler):
    def __init__(self, data: bytes, archive: zipfile.ZipFile, prefix: str):
        super().__init__(io.BytesIO(data))
        self._archive, self._prefix = archive, prefix

    def find_class(self, module: str, name: str):
        # Every callable a pickle can invoke (GLOBAL, STACK_GLOBAL, INST, OBJ, EXT*) comes from here.
        qualified = f"{module}.{name}"
        if module == "torch" and name in _STORAGE_DTYPES:
            return _Storage(_STORAGE_DTYPES[name])
        found = _MODULE_CLASSES.get(qualified) or _FUNCTIONS.get(qualified)
        if found is None:
            raise UnsafeCheckpointError(f"refers to {qualified}, which a whole-module file may not load (unpickling it could run code)", [qualified])
        return found

    def persistent_load(self, saved_id):
        # ("storage", storage type, key, location, numel): the bytes are archive/data/<key>;
        # the location (say cuda:0) is ignored, tensors are rebuilt on the CPU.
        if not (isinstance(saved_id, tuple) and len(saved_id) >= 3 and saved_id[0] == "storage" and isinstance(saved_id[1], _Storage)):
            raise CheckpointError(f"unexpected persistent id {saved_id!r}")
        try:
            data = self._archive.read(f"{self._prefix}data/{saved_id[2]}")
        except KeyError:
            raise CheckpointError(f"the archive lacks the tensor data {saved_id[2]!r}") from None
        return saved_id[1].dtype, data


def _unpickle(p: Path):
    if not zipfile.is_zipfile(p):
        raise CheckpointError(f"{p} is not a zip-format PyTorch file (torch >= 1.6); older whole-module files are not supported")
    with zipfile.ZipFile(p) as archive:
        pickles = [n for n in archive.namelist() if n.endswith("data.pkl") and n.count("/") == 1]
        if len(pickles) != 1:
            raise CheckpointError(f"{p} has no single <archive>/data.pkl record")
        prefix = pickles[0][: -len("data.pkl")]
        if f"{prefix}byteorder" in archive.namelist() and archive.read(f"{prefix}byteorder") != b"little":
            raise CheckpointError(f"{p} was saved on a big-endian machine, which is not supported")
        return _RestrictedUnpickler(archive.read(pickles[0]), archive, prefix).load()


def _tensor(obj: _StandIn, name: str):
    d = vars(obj)
    for table in ("_parameters", "_buffers"):
        if isinstance(d.get(table), dict) and d[table].get(name) is not None:
            return d[table][name]
    return d.get(name)  # a plain attribute (a tensor or a number)


def read_pickled_module(path: str | Path, device: str | torch.device = "cpu") -> dict:
    """A Noise-NCA state dict (w1.weight, w1.bias, w2.weight and noise_level when present) from a
    whole-module file of the seed paper's notebook, on `device`."""
    p = Path(path)
    dev = map_device(device)
    try:
        top = _unpickle(p)
    except UnsafeCheckpointError as e:
        raise UnsafeCheckpointError(f"{p} {e}", e.refused) from None
    except CheckpointError:
        raise
    except Exception as e:  # a corrupt pickle raises many types; all mean "unreadable"
        raise CheckpointError(f"{p} is not a readable whole-module file: {e}") from None
    if not (isinstance(top, _StandIn) and top.pickled_as == NOTEBOOK_CLASS):
        raise CheckpointError(f"{p} holds a {type(top).__name__}, not a pickled {NOTEBOOK_CLASS}")
    modules = vars(top).get("_modules") or {}
    state = {}
    for sub in ("w1", "w2"):
        conv = modules.get(sub)
        if not (isinstance(conv, _StandIn) and conv.pickled_as == "torch.nn.modules.conv.Conv2d"):
            raise CheckpointError(f"{p}: {NOTEBOOK_CLASS}.{sub} is missing or not a Conv2d")
        for kind in ("weight", "bias"):
            value = _tensor(conv, kind)
            if value is not None:  # absent ones are reported by model_from_state_dict
                state[f"{sub}.{kind}"] = value
    if "w2.bias" in state:  # Noise-NCA's second layer has no bias, nor has our format
        raise CheckpointError(f"{p}: w2 has a bias, which Noise-NCA models do not")
    noise = _tensor(top, "noise_level")
    if noise is not None:
        state["noise_level"] = noise
    if not all(isinstance(v, torch.Tensor) or k == "noise_level" for k, v in state.items()):
        raise CheckpointError(f"{p}: the weights of w1 and w2 are not tensors")
    return {k: v.to(dev) if isinstance(v, torch.Tensor) else v for k, v in state.items()}


__all__ = ["NOTEBOOK_CLASS", "read_pickled_module"]
