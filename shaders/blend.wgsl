// Blends two models' fields cell by cell: k = (1 - a) k + a other, where k is the first model's
// f(input) (already written by the field kernel), `other` the partner model's f(input), and a the
// cell's blend amount in [0, 1] (docs/method.md, "Blending two models"). mix() is exactly that
// expression, so a = 0 keeps k and a = 1 gives other.

override WG_X: u32 = 8u;
override WG_Y: u32 = 8u;
// Model facts, set by the pipeline (src/gpu/shader-source.ts): vec4 quads per cell, ceil(C / 4).
override C4: u32;

struct BlendParams {
  width: u32,
  height: u32,
  _pad0: u32,
  _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: BlendParams;
@group(0) @binding(1) var<storage, read> other: array<vec4f>;
@group(0) @binding(2) var<storage, read> amount: array<f32>;
@group(0) @binding(3) var<storage, read_write> k: array<vec4f>;

@compute @workgroup_size(WG_X, WG_Y)
fn main(@builtin(global_invocation_id) gid: vec3u) {
  if (gid.x >= params.width || gid.y >= params.height) {
    return;
  }
  let cell = gid.y * params.width + gid.x;
  let a = amount[cell];
  for (var q = 0u; q < C4; q++) {
    let i = cell * C4 + q;
    k[i] = mix(k[i], other[i], vec4f(a));
  }
}
