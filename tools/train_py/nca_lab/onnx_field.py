"""The update field f(s) as an ONNX graph for onnxruntime-web, built node by node.

No tracing exporter: the graph is small and written explicitly so its inputs, opset and
operators are exactly those documented in docs/model-format.md. Circular padding is
Slice + Concat (supported by every backend, unlike Pad mode 'wrap'). The five raw stencils
(id, sobel_x, sobel_y, lap_x, lap_y, the last two from the model's Laplacian split) are scaled
per pixel by (1, 1/dx, 1/dy, 1/dx^2, 1/dy^2) and the Laplacian's two halves are summed inside
W1, whose Laplacian column is duplicated.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from .model import NoiseNCA, raw_stencils

OPSET = 18
INT_MAX = np.iinfo(np.int64).max


def _const(name: str, arr: np.ndarray) -> onnx.TensorProto:
    return numpy_helper.from_array(np.ascontiguousarray(arr), name)


def build_field_graph(model: NoiseNCA) -> onnx.ModelProto:
    c, h = model.config.channels, model.config.hidden
    w1 = model.w1.weight.detach().reshape(h, c, 4).numpy()
    w1_raw = np.concatenate([w1, w1[:, :, 3:4]], axis=2).reshape(h, 5 * c, 1, 1)  # [id, sx, sy, lapx, lapy]
    stencils = raw_stencils(model.config.laplacian_split).numpy().astype(np.float32)  # the model's split
    inits = [
        _const("stencils", np.tile(stencils, (c, 1, 1))[:, None]),  # [5C, 1, 3, 3]
        _const("w1", w1_raw.astype(np.float32)),
        _const("b1", model.w1.bias.detach().numpy().astype(np.float32)),
        _const("w2", model.w2.weight.detach().numpy().reshape(c, h, 1, 1).astype(np.float32)),
        _const("one", np.ones((), np.float32)),
        _const("last_start", np.array([-1], np.int64)),
        _const("first_start", np.array([0], np.int64)),
        _const("first_end", np.array([1], np.int64)),
        _const("int_max", np.array([INT_MAX], np.int64)),
        _const("axis_h", np.array([2], np.int64)),
        _const("axis_w", np.array([3], np.int64)),
        _const("grouped_shape", np.array([0, c, 5, -1], np.int64)),
        _const("map_shape", np.array([0, 1, 1, -1], np.int64)),
    ]

    def wrap(src: str, axis: str, out: str) -> list[onnx.NodeProto]:
        return [
            helper.make_node("Slice", [src, "last_start", "int_max", axis], [f"{out}_last"]),
            helper.make_node("Slice", [src, "first_start", "first_end", axis], [f"{out}_first"]),
            helper.make_node("Concat", [f"{out}_last", src, f"{out}_first"], [out], axis=int(axis[-1] == "w") + 2),
        ]

    nodes = [
        *wrap("state", "axis_w", "pad_w"),
        *wrap("pad_w", "axis_h", "padded"),
        helper.make_node("Conv", ["padded", "stencils"], ["raw"], group=c, kernel_shape=[3, 3]),
        # per-pixel scale [N or 1, 1, 5, H*W or 1] = (1, 1/dx, 1/dy, 1/dx^2, 1/dy^2)
        helper.make_node("Reshape", ["inv_dx", "map_shape"], ["idx"]),
        helper.make_node("Reshape", ["inv_dy", "map_shape"], ["idy"]),
        # inv_dx and inv_dy may differ in shape (a map and a scalar): broadcast both to a common one.
        helper.make_node("Add", ["idx", "idy"], ["idx_plus_idy"]),
        helper.make_node("Shape", ["idx_plus_idy"], ["scale_shape"]),
        helper.make_node("Expand", ["idx", "scale_shape"], ["idx_full"]),
        helper.make_node("Expand", ["idy", "scale_shape"], ["idy_full"]),
        helper.make_node("Expand", ["one", "scale_shape"], ["ones"]),
        helper.make_node("Mul", ["idx_full", "idx_full"], ["idx2"]),
        helper.make_node("Mul", ["idy_full", "idy_full"], ["idy2"]),
        helper.make_node("Concat", ["ones", "idx_full", "idy_full", "idx2", "idy2"], ["scale"], axis=2),
        helper.make_node("Reshape", ["raw", "grouped_shape"], ["raw_grouped"]),
        helper.make_node("Mul", ["raw_grouped", "scale"], ["scaled"]),
        helper.make_node("Shape", ["raw"], ["raw_shape"]),
        helper.make_node("Reshape", ["scaled", "raw_shape"], ["perception"]),
        helper.make_node("Conv", ["perception", "w1", "b1"], ["hidden_pre"], kernel_shape=[1, 1]),
        helper.make_node("Relu", ["hidden_pre"], ["hidden"]),
        helper.make_node("Conv", ["hidden", "w2"], ["ds"], kernel_shape=[1, 1]),
    ]
    graph = helper.make_graph(
        nodes,
        "noise_nca_field",
        [
            helper.make_tensor_value_info("state", TensorProto.FLOAT, ["N", c, "H", "W"]),
            helper.make_tensor_value_info("inv_dx", TensorProto.FLOAT, ["Nd", 1, "Hd", "Wd"]),
            helper.make_tensor_value_info("inv_dy", TensorProto.FLOAT, ["Nd", 1, "Hd", "Wd"]),
        ],
        [helper.make_tensor_value_info("ds", TensorProto.FLOAT, ["N", c, "H", "W"])],
        inits,
    )
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="nca_lab")
    m.ir_version = 8  # readable by every onnxruntime-web 1.14+
    onnx.checker.check_model(m, full_check=True)
    return m


def field_onnx_bytes(model: NoiseNCA) -> bytes:
    """field.onnx's bytes: the same weights always give the same bytes (model.json records their
    SHA-256, and the loader checks the graph against model.json; docs/model-format.md)."""
    return build_field_graph(model).SerializeToString()


def write_field_onnx(model: NoiseNCA, path: str | Path) -> None:
    Path(path).write_bytes(field_onnx_bytes(model))
