// One Runge-Kutta linear combination: out = base + dt * sum_t coef_t * k[stage_t].
// Used for stage inputs (out = the stage buffer) and for the final combination
// (out = the other state buffer of the ping-pong pair). All stages' k live in one
// buffer, `k_stride` vec4s apart.

override WG_X: u32 = 8u;
override WG_Y: u32 = 8u;
// Model facts, set by the pipeline (src/gpu/shader-source.ts): vec4 quads per cell, ceil(C / 4).
override C4: u32;

// CombineParams.coef and .stage hold 8 terms (the runtime reads that count from this struct, MAX_COMBINE_TERMS).
const MAX_TERMS: u32 = 8u;

struct CombineParams {
  width: u32,
  height: u32,
  n_terms: u32,
  k_stride: u32,
  coef: array<vec4f, 2>,
  stage: array<vec4u, 2>,
}

@group(0) @binding(0) var<uniform> params: CombineParams;
@group(0) @binding(1) var<storage, read> base: array<vec4f>;
@group(0) @binding(2) var<storage, read> k: array<vec4f>;
@group(0) @binding(3) var<storage, read> dt: array<f32>;
@group(0) @binding(4) var<storage, read_write> out: array<vec4f>;

@compute @workgroup_size(WG_X, WG_Y)
fn main(@builtin(global_invocation_id) gid: vec3u) {
  if (gid.x >= params.width || gid.y >= params.height) {
    return;
  }
  let cell = gid.y * params.width + gid.x;
  let h = dt[cell];
  let n = min(params.n_terms, MAX_TERMS);
  for (var q = 0u; q < C4; q++) {
    let i = cell * C4 + q;
    var sum = vec4f(0.0);
    for (var t = 0u; t < n; t++) {
      let c = params.coef[t / 4u][t % 4u];
      let s = params.stage[t / 4u][t % 4u];
      sum += c * k[s * params.k_stride + i];
    }
    out[i] = base[i] + h * sum;
  }
}
