// The embedded pair's error norm, first pass: per workgroup, the sum over its cells and
// channels of (e / sc)^2 with e = h * sum_t coef_t * k[stage_t] (the error estimate
// dt * sum_i (b_i - b_hat_i) k_i) and sc = atol + rtol * max(|y0|, |y1|) (Hairer's RMS norm;
// the mean and root are taken on the CPU from the total, shaders/sum.wgsl). Padding lanes of
// the last channel quad count as zero. A NaN or infinity makes the total non-finite, which
// the controller treats as a rejected step.

override WG_X: u32 = 8u;
override WG_Y: u32 = 8u;
// Model facts, set by the pipeline (src/gpu/shader-source.ts).
override C4: u32;
override CHANNELS: u32;

// ErrorNormParams.coef and .stage hold 8 terms, as CombineParams does (MAX_COMBINE_TERMS).
const MAX_TERMS: u32 = 8u;
// The largest workgroup (maxComputeInvocationsPerWorkgroup is at least 256).
const MAX_INVOCATIONS: u32 = 256u;

struct ErrorNormParams {
  width: u32,
  height: u32,
  n_terms: u32,
  k_stride: u32,
  coef: array<vec4f, 2>,
  stage: array<vec4u, 2>,
  h: f32,
  rtol: f32,
  atol: f32,
  groups_x: u32,
}

@group(0) @binding(0) var<uniform> params: ErrorNormParams;
@group(0) @binding(1) var<storage, read> y0: array<vec4f>;
@group(0) @binding(2) var<storage, read> y1: array<vec4f>;
@group(0) @binding(3) var<storage, read> k: array<vec4f>;
@group(0) @binding(4) var<storage, read_write> partial: array<f32>;

var<workgroup> sums: array<f32, MAX_INVOCATIONS>;

@compute @workgroup_size(WG_X, WG_Y)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_index) li: u32) {
  var acc = 0.0;
  // No early return: every invocation reaches the barriers below.
  if (gid.x < params.width && gid.y < params.height) {
    let cell = gid.y * params.width + gid.x;
    let n = min(params.n_terms, MAX_TERMS);
    for (var q = 0u; q < C4; q++) {
      let i = cell * C4 + q;
      var sum = vec4f(0.0);
      for (var t = 0u; t < n; t++) {
        let c = params.coef[t / 4u][t % 4u];
        let s = params.stage[t / 4u][t % 4u];
        sum += c * k[s * params.k_stride + i];
      }
      let sc = vec4f(params.atol) + params.rtol * max(abs(y0[i]), abs(y1[i]));
      let lane = vec4u(0u, 1u, 2u, 3u) + vec4u(q * 4u);
      let v = select(vec4f(0.0), (params.h * sum) / sc, lane < vec4u(CHANNELS));
      acc += dot(v, v);
    }
  }
  sums[li] = acc;
  workgroupBarrier();
  // Tree reduction over the WG_X * WG_Y values (any count up to MAX_INVOCATIONS).
  let count = WG_X * WG_Y;
  for (var s = MAX_INVOCATIONS / 2u; s > 0u; s = s / 2u) {
    if (li < s && li + s < count) {
      sums[li] += sums[li + s];
    }
    workgroupBarrier();
  }
  if (li == 0u) {
    partial[wid.y * params.groups_x + wid.x] = sums[0];
  }
}
