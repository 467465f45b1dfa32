"""The update field f(s) as an ONNX graph for onnxruntime-web, built node by node.

No tracing exporter: the graph is small and written explicitly so its inputs, opset and
operators are exactly those documented in docs/model-format.md. Circular padding is
Slice + Concat (supported by every backend, unlike Pad mode 'wrap'). The five raw stencils
(id, sobel_x, sobel_y, lap_x, lap_y, the last two from the model's Laplacian split) are scaled
per pixel by (1, 1/dx, 1/dy, 1/dx^2, 1/dy^2), the Sobel pair is turned by the perception angle
(docs/method.md, "Rotation and alignment of the perception"), and the Laplacian's two halves are
summed inside W1, whose Laplacian column is duplicated.

The rotation is two element-wise products and a sum, with no per-slot slicing: with
swapped = raw[(0, 2, 1, 3, 4)] = (id, sy, sx, lap_x, lap_y),
  rotated = raw * (1, c/dx, c/dy, 1/dx^2, 1/dy^2) + swapped * (0, -s/dy, s/dx, 0, 0),
so slot 1 = c/dx sx - s/dy sy and slot 2 = c/dy sy + s/dx sx; at angle 0 every added term is
(+-)0, so the result is bit-identical to the graph before the angle input.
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


def build_field_graph(model: NoiseNCA, angle_input: bool = True) -> onnx.ModelProto:
    """The field graph of docs/model-format.md. angle_input=False builds the graph of before the
    angle input (three inputs, 24 nodes), unchanged: only so that the migration
    (nca_lab/migrate.py) can recognise a pre-angle field.onnx of a model.json's weights byte for
    byte and rebuild it; nothing exports it."""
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
    inputs = [
        helper.make_tensor_value_info("state", TensorProto.FLOAT, ["N", c, "H", "W"]),
        helper.make_tensor_value_info("inv_dx", TensorProto.FLOAT, ["Nd", 1, "Hd", "Wd"]),
        helper.make_tensor_value_info("inv_dy", TensorProto.FLOAT, ["Nd", 1, "Hd", "Wd"]),
    ]
    if angle_input:
        inits += [
            _const("zero", np.zeros((), np.float32)),
            _const("swap_index", np.array([0, 2, 1, 3, 4], np.int64)),  # (id, sx, sy, ..) -> (id, sy, sx, ..)
        ]
        inputs.append(helper.make_tensor_value_info("angle", TensorProto.FLOAT, ["Nd", 1, "Hd", "Wd"]))
    graph = helper.make_graph(
        _angle_nodes(c) if angle_input else _pre_angle_nodes(c),
        "noise_nca_field",
        inputs,
        [helper.make_tensor_value_info("ds", TensorProto.FLOAT, ["N", c, "H", "W"])],
        inits,
    )
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="nca_lab")
    m.ir_version = 8  # readable by every onnxruntime-web 1.14+
    onnx.checker.check_model(m, full_check=True)
    return m


def _wrap(src: str, axis: str, out: str) -> list[onnx.NodeProto]:
    """Circular padding by one row / column on axis: Concat(last slice, src, first slice)."""
    return [
        helper.make_node("Slice", [src, "last_start", "int_max", axis], [f"{out}_last"]),
        helper.make_node("Slice", [src, "first_start", "first_end", axis], [f"{out}_first"]),
        helper.make_node("Concat", [f"{out}_last", src, f"{out}_first"], [out], axis=int(axis[-1] == "w") + 2),
    ]


def _raw(c: int) -> list[onnx.NodeProto]:
    """Nodes 1-7: pad circularly, then the five raw stencils of every channel (one grouped Conv)."""
    return [
        *_wrap("state", "axis_w", "pad_w"),
        *_wrap("pad_w", "axis_h", "padded"),
        helper.make_node("Conv", ["padded", "stencils"], ["raw"], group=c, kernel_shape=[3, 3]),
    ]


def _mlp() -> list[onnx.NodeProto]:
    """The last three nodes: ds = W2 . relu(W1 . perception + b1), as 1x1 convolutions."""
    return [
        helper.make_node("Conv", ["perception", "w1", "b1"], ["hidden_pre"], kernel_shape=[1, 1]),
        helper.make_node("Relu", ["hidden_pre"], ["hidden"]),
        helper.make_node("Conv", ["hidden", "w2"], ["ds"], kernel_shape=[1, 1]),
    ]


def _angle_nodes(c: int) -> list[onnx.NodeProto]:
    """The 39 nodes of the graph (src/onnx/field-graph.ts mirrors them one by one)."""
    return [
        *_raw(c),
        # per-pixel maps [N or 1, 1, 1, H*W or 1] of 1/dx, 1/dy and the angle
        helper.make_node("Reshape", ["inv_dx", "map_shape"], ["idx"]),
        helper.make_node("Reshape", ["inv_dy", "map_shape"], ["idy"]),
        helper.make_node("Reshape", ["angle", "map_shape"], ["ang"]),
        # The three may differ in shape (maps and scalars): broadcast all to a common one.
        helper.make_node("Add", ["idx", "idy"], ["idx_plus_idy"]),
        helper.make_node("Add", ["idx_plus_idy", "ang"], ["map_sum"]),
        helper.make_node("Shape", ["map_sum"], ["scale_shape"]),
        helper.make_node("Expand", ["idx", "scale_shape"], ["idx_full"]),
        helper.make_node("Expand", ["idy", "scale_shape"], ["idy_full"]),
        helper.make_node("Expand", ["ang", "scale_shape"], ["ang_full"]),
        helper.make_node("Expand", ["one", "scale_shape"], ["ones"]),
        helper.make_node("Expand", ["zero", "scale_shape"], ["zeros"]),
        helper.make_node("Cos", ["ang_full"], ["cos"]),
        helper.make_node("Sin", ["ang_full"], ["sin"]),
        helper.make_node("Mul", ["idx_full", "idx_full"], ["idx2"]),
        helper.make_node("Mul", ["idy_full", "idy_full"], ["idy2"]),
        helper.make_node("Mul", ["cos", "idx_full"], ["c_idx"]),
        helper.make_node("Mul", ["cos", "idy_full"], ["c_idy"]),
        helper.make_node("Mul", ["sin", "idx_full"], ["s_idx"]),
        helper.make_node("Mul", ["sin", "idy_full"], ["s_idy"]),
        helper.make_node("Neg", ["s_idy"], ["neg_s_idy"]),
        # [., 1, 5, .]: the scale of (id, sx, sy, lap_x, lap_y), and that of swapped (id, sy, sx, lap_x, lap_y)
        helper.make_node("Concat", ["ones", "c_idx", "c_idy", "idx2", "idy2"], ["scale"], axis=2),
        helper.make_node("Concat", ["zeros", "neg_s_idy", "s_idx", "zeros", "zeros"], ["cross_scale"], axis=2),
        helper.make_node("Reshape", ["raw", "grouped_shape"], ["raw_grouped"]),
        helper.make_node("Gather", ["raw_grouped", "swap_index"], ["swapped"], axis=2),
        helper.make_node("Mul", ["raw_grouped", "scale"], ["scaled"]),
        helper.make_node("Mul", ["swapped", "cross_scale"], ["cross"]),
        helper.make_node("Add", ["scaled", "cross"], ["rotated"]),
        helper.make_node("Shape", ["raw"], ["raw_shape"]),
        helper.make_node("Reshape", ["rotated", "raw_shape"], ["perception"]),
        *_mlp(),
    ]


def _pre_angle_nodes(c: int) -> list[onnx.NodeProto]:
    """The 24 nodes of the graph before the angle input, as they were (for the migration only)."""
    return [
        *_raw(c),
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
        *_mlp(),
    ]


def field_onnx_bytes(model: NoiseNCA, angle_input: bool = True) -> bytes:
    """field.onnx's bytes: the same weights always give the same bytes (model.json records their
    SHA-256, and the loader checks the graph against model.json; docs/model-format.md).
    angle_input=False gives the pre-angle graph, for the migration only (build_field_graph)."""
    return build_field_graph(model, angle_input).SerializeToString()


def write_field_onnx(model: NoiseNCA, path: str | Path) -> None:
    Path(path).write_bytes(field_onnx_bytes(model))
