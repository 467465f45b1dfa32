// The second pass of a reduction: one workgroup sums `count` floats into total[0]
// (the error norm's per-workgroup partial sums, shaders/error-norm.wgsl).

override WG_X: u32 = 8u;
override WG_Y: u32 = 8u;

// The largest workgroup (maxComputeInvocationsPerWorkgroup is at least 256).
const MAX_INVOCATIONS: u32 = 256u;

struct SumParams {
  count: u32,
  _pad0: u32,
  _pad1: u32,
  _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: SumParams;
@group(0) @binding(1) var<storage, read> values: array<f32>;
@group(0) @binding(2) var<storage, read_write> total: array<f32>;

var<workgroup> sums: array<f32, MAX_INVOCATIONS>;

@compute @workgroup_size(WG_X, WG_Y)
fn main(@builtin(local_invocation_index) li: u32) {
  let count = WG_X * WG_Y;
  var acc = 0.0;
  for (var i = li; i < params.count; i += count) {
    acc += values[i];
  }
  sums[li] = acc;
  workgroupBarrier();
  for (var s = MAX_INVOCATIONS / 2u; s > 0u; s = s / 2u) {
    if (li < s && li + s < count) {
      sums[li] += sums[li + s];
    }
    workgroupBarrier();
  }
  if (li == 0u) {
    total[0] = sums[0];
  }
}
