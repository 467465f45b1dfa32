// The cheap divergence check: flag bit 1 if any value is NaN or infinite, bit 2 if any
// |value| exceeds the bound. NaN is detected from the bits, because a compiler may
// assume float values are finite and fold an `x != x` test away.

override WG_X: u32 = 8u;
override WG_Y: u32 = 8u;
// Model facts, set by the pipeline (src/gpu/shader-source.ts): vec4 quads per cell, ceil(C / 4).
override C4: u32;

struct CheckParams {
  width: u32,
  height: u32,
  bound: f32,
  _pad0: u32,
}

@group(0) @binding(0) var<uniform> params: CheckParams;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(2) var<storage, read_write> flag: atomic<u32>;

@compute @workgroup_size(WG_X, WG_Y)
fn main(@builtin(global_invocation_id) gid: vec3u) {
  if (gid.x >= params.width || gid.y >= params.height) {
    return;
  }
  let cell = gid.y * params.width + gid.x;
  var bits = 0u;
  for (var q = 0u; q < C4; q++) {
    let v = state[cell * C4 + q];
    let exponent = bitcast<vec4u>(v) & vec4u(0x7f800000u);
    if (any(exponent == vec4u(0x7f800000u))) {
      bits |= 1u;
    } else if (any(abs(v) > vec4f(params.bound))) {
      bits |= 2u;
    }
  }
  // Only diverged cells touch the atomic, so a healthy state costs no contention.
  if (bits != 0u) {
    atomicOr(&flag, bits);
  }
}
