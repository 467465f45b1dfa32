import { IDENTITY_STENCIL, SOBEL_X_STENCIL } from '../model/constants.generated.js';
import { LAPLACIAN_SPLITS, type NcaModel } from '../model/model.js';
import { FLOAT, INT64 } from './onnx-graph.js';

// The field graph that tools/train_py/nca_lab/onnx_field.py builds for a model, node by node
// (docs/model-format.md, "field.onnx"): what field-onnx-check.ts holds a field.onnx to. The
// weights come from model.json, so a field.onnx that passes runs model.json's model.

export const IR_VERSION = 8;
export const OPSET = 18;

export interface ExpectedTensor {
  readonly name: string;
  readonly dataType: typeof FLOAT | typeof INT64;
  readonly dims: readonly number[];
  /** Little-endian element bytes. */
  readonly data: Uint8Array;
  /** Where a mismatch is explained: the model.json field the values come from. */
  readonly source: string;
}

export interface ExpectedNode {
  readonly opType: string;
  readonly inputs: readonly string[];
  readonly outputs: readonly string[];
  /** INT (type 2) attributes by name. */
  readonly ints?: Readonly<Record<string, number>>;
  /** INTS (type 7) attributes by name. */
  readonly intLists?: Readonly<Record<string, readonly number[]>>;
}

export interface ExpectedIo {
  readonly name: string;
  /** Per dimension: a fixed size, or null for a free one (a dim_param). */
  readonly dims: readonly (number | null)[];
}

export interface ExpectedGraph {
  readonly inputs: readonly ExpectedIo[];
  readonly outputs: readonly ExpectedIo[];
  readonly initializers: readonly ExpectedTensor[];
  readonly nodes: readonly ExpectedNode[];
}

const INT64_MAX = 0x7fffffffffffffffn;
const transpose3 = (m: readonly number[]): number[] => [0, 3, 6, 1, 4, 7, 2, 5, 8].map((i) => m[i] ?? Number.NaN);

function floats(name: string, dims: readonly number[], values: ArrayLike<number>, source: string): ExpectedTensor {
  const data = new Uint8Array(values.length * 4);
  const view = new DataView(data.buffer);
  for (let i = 0; i < values.length; i++) view.setFloat32(i * 4, values[i] ?? Number.NaN, true);
  return { name, dataType: FLOAT, dims, data, source };
}

function int64s(name: string, values: readonly bigint[]): ExpectedTensor {
  const data = new Uint8Array(values.length * 8);
  const view = new DataView(data.buffer);
  for (const [i, v] of values.entries()) view.setBigInt64(i * 8, v, true);
  return { name, dataType: INT64, dims: [values.length], data, source: 'the field graph' };
}

/** W1 with the Laplacian column duplicated: feature 5c + k, k in (id, sx, sy, lap_x, lap_y), from model.json's 4c + f. */
function rawW1(model: NcaModel): Float32Array {
  const { channels: c, hidden: h, w1 } = model;
  const out = new Float32Array(h * 5 * c);
  for (let j = 0; j < h; j++) {
    for (let ch = 0; ch < c; ch++) {
      for (let k = 0; k < 5; k++) out[j * 5 * c + 5 * ch + k] = w1[j * 4 * c + 4 * ch + Math.min(k, 3)] ?? Number.NaN;
    }
  }
  return out;
}

/** The five raw stencils of each channel (identity, sobel_x, sobel_y, lap_x, lap_y of the model's split). */
function stencils(model: NcaModel): number[] {
  const lapX = LAPLACIAN_SPLITS[model.laplacianSplit];
  const five = [...IDENTITY_STENCIL, ...SOBEL_X_STENCIL, ...transpose3(SOBEL_X_STENCIL), ...lapX, ...transpose3(lapX)];
  return Array.from({ length: model.channels }, () => five).flat();
}

/** Slice + Concat: circular padding of one row / column on `axis` (onnx_field.py's wrap). */
function wrap(src: string, axis: 'axis_h' | 'axis_w', out: string): ExpectedNode[] {
  return [
    { opType: 'Slice', inputs: [src, 'last_start', 'int_max', axis], outputs: [`${out}_last`] },
    { opType: 'Slice', inputs: [src, 'first_start', 'first_end', axis], outputs: [`${out}_first`] },
    { opType: 'Concat', inputs: [`${out}_last`, src, `${out}_first`], outputs: [out], ints: { axis: axis === 'axis_w' ? 3 : 2 } },
  ];
}

export function expectedFieldGraph(model: NcaModel): ExpectedGraph {
  const { channels: c, hidden: h } = model;
  return {
    inputs: [
      { name: 'state', dims: [null, c, null, null] },
      { name: 'inv_dx', dims: [null, 1, null, null] },
      { name: 'inv_dy', dims: [null, 1, null, null] },
      { name: 'angle', dims: [null, 1, null, null] },
    ],
    outputs: [{ name: 'ds', dims: [null, c, null, null] }],
    initializers: [
      floats('stencils', [5 * c, 1, 3, 3], stencils(model), 'laplacian_split'),
      floats('w1', [h, 5 * c, 1, 1], rawW1(model), 'weights.w1'),
      floats('b1', [h], model.b1, 'weights.b1'),
      floats('w2', [c, h, 1, 1], model.w2, 'weights.w2'),
      // np.ascontiguousarray makes onnx_field.py's 0-d ones a 1-element vector.
      floats('one', [1], [1], 'the field graph'),
      int64s('last_start', [-1n]),
      int64s('first_start', [0n]),
      int64s('first_end', [1n]),
      int64s('int_max', [INT64_MAX]),
      int64s('axis_h', [2n]),
      int64s('axis_w', [3n]),
      int64s('grouped_shape', [0n, BigInt(c), 5n, -1n]),
      int64s('map_shape', [0n, 1n, 1n, -1n]),
      floats('zero', [1], [0], 'the field graph'),
      // (id, sx, sy, lap_x, lap_y) -> (id, sy, sx, lap_x, lap_y): each Sobel feature meets the other's rotation term.
      int64s('swap_index', [0n, 2n, 1n, 3n, 4n]),
    ],
    nodes: [
      ...wrap('state', 'axis_w', 'pad_w'),
      ...wrap('pad_w', 'axis_h', 'padded'),
      { opType: 'Conv', inputs: ['padded', 'stencils'], outputs: ['raw'], ints: { group: c }, intLists: { kernel_shape: [3, 3] } },
      { opType: 'Reshape', inputs: ['inv_dx', 'map_shape'], outputs: ['idx'] },
      { opType: 'Reshape', inputs: ['inv_dy', 'map_shape'], outputs: ['idy'] },
      { opType: 'Reshape', inputs: ['angle', 'map_shape'], outputs: ['ang'] },
      // The three maps may differ in shape (a map and scalars): broadcast all to a common one.
      { opType: 'Add', inputs: ['idx', 'idy'], outputs: ['idx_plus_idy'] },
      { opType: 'Add', inputs: ['idx_plus_idy', 'ang'], outputs: ['map_sum'] },
      { opType: 'Shape', inputs: ['map_sum'], outputs: ['scale_shape'] },
      { opType: 'Expand', inputs: ['idx', 'scale_shape'], outputs: ['idx_full'] },
      { opType: 'Expand', inputs: ['idy', 'scale_shape'], outputs: ['idy_full'] },
      { opType: 'Expand', inputs: ['ang', 'scale_shape'], outputs: ['ang_full'] },
      { opType: 'Expand', inputs: ['one', 'scale_shape'], outputs: ['ones'] },
      { opType: 'Expand', inputs: ['zero', 'scale_shape'], outputs: ['zeros'] },
      { opType: 'Cos', inputs: ['ang_full'], outputs: ['cos'] },
      { opType: 'Sin', inputs: ['ang_full'], outputs: ['sin'] },
      { opType: 'Mul', inputs: ['idx_full', 'idx_full'], outputs: ['idx2'] },
      { opType: 'Mul', inputs: ['idy_full', 'idy_full'], outputs: ['idy2'] },
      { opType: 'Mul', inputs: ['cos', 'idx_full'], outputs: ['c_idx'] },
      { opType: 'Mul', inputs: ['cos', 'idy_full'], outputs: ['c_idy'] },
      { opType: 'Mul', inputs: ['sin', 'idx_full'], outputs: ['s_idx'] },
      { opType: 'Mul', inputs: ['sin', 'idy_full'], outputs: ['s_idy'] },
      { opType: 'Neg', inputs: ['s_idy'], outputs: ['neg_s_idy'] },
      // perception = raw * scale + swapped * cross_scale: sx' = c sx / dx - s sy / dy, sy' = c sy / dy + s sx / dx.
      { opType: 'Concat', inputs: ['ones', 'c_idx', 'c_idy', 'idx2', 'idy2'], outputs: ['scale'], ints: { axis: 2 } },
      { opType: 'Concat', inputs: ['zeros', 'neg_s_idy', 's_idx', 'zeros', 'zeros'], outputs: ['cross_scale'], ints: { axis: 2 } },
      { opType: 'Reshape', inputs: ['raw', 'grouped_shape'], outputs: ['raw_grouped'] },
      { opType: 'Gather', inputs: ['raw_grouped', 'swap_index'], outputs: ['swapped'], ints: { axis: 2 } },
      { opType: 'Mul', inputs: ['raw_grouped', 'scale'], outputs: ['scaled'] },
      { opType: 'Mul', inputs: ['swapped', 'cross_scale'], outputs: ['cross'] },
      { opType: 'Add', inputs: ['scaled', 'cross'], outputs: ['rotated'] },
      { opType: 'Shape', inputs: ['raw'], outputs: ['raw_shape'] },
      { opType: 'Reshape', inputs: ['rotated', 'raw_shape'], outputs: ['perception'] },
      { opType: 'Conv', inputs: ['perception', 'w1', 'b1'], outputs: ['hidden_pre'], intLists: { kernel_shape: [1, 1] } },
      { opType: 'Relu', inputs: ['hidden_pre'], outputs: ['hidden'] },
      { opType: 'Conv', inputs: ['hidden', 'w2'], outputs: ['ds'], intLists: { kernel_shape: [1, 1] } },
    ],
  };
}
