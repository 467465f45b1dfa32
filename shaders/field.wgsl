// The update field f(s) = W2 . relu(W1 . perc(s) + b1), perception and MLP fused, one
// invocation per cell. CHANNELS, C4 (= ceil(CHANNELS / 4)) and HIDDEN are `const`s
// prepended by the pipeline builder (src/gpu/shader-source.ts): private arrays need
// constant sizes, and they are the pipeline cache key anyway.
//
// Layout: a state is C4 vec4 per cell, cell-major: state[(y * width + x) * C4 + q]
// holds channels 4q..4q+3 (padding channels are zero). For each channel quad the
// four filter responses are four vec4s, so W1 is stored as
// w1[(j * C4 + q) * 4 + f] = W1[j, 4 * (4q + i) + f] in component i.

override WG_X: u32 = 8u;
override WG_Y: u32 = 8u;

struct FieldParams {
  width: u32,
  height: u32,
  _pad0: u32,
  _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: FieldParams;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(2) var<storage, read> w1: array<vec4f>;
@group(0) @binding(3) var<storage, read> b1: array<f32>;
// w2t[j * C4 + q] component i = W2[4q + i, j]
@group(0) @binding(4) var<storage, read> w2t: array<vec4f>;
// Per-cell inverse grid spacing (1 / dx, 1 / dy).
@group(0) @binding(5) var<storage, read> spacing: array<vec2f>;
@group(0) @binding(6) var<storage, read_write> k_out: array<vec4f>;

fn cell(x: u32, y: u32, q: u32) -> vec4f {
  return state[(y * params.width + x) * C4 + q];
}

@compute @workgroup_size(WG_X, WG_Y)
fn main(@builtin(global_invocation_id) gid: vec3u) {
  let w = params.width;
  let h = params.height;
  if (gid.x >= w || gid.y >= h) {
    return;
  }
  let x = gid.x;
  let y = gid.y;
  // Torus neighbours.
  let xl = select(x - 1u, w - 1u, x == 0u);
  let xr = select(x + 1u, 0u, x + 1u == w);
  let yu = select(y - 1u, h - 1u, y == 0u);
  let yd = select(y + 1u, 0u, y + 1u == h);
  let inv = spacing[y * w + x];
  let inv_dx2 = inv.x * inv.x;
  let inv_dy2 = inv.y * inv.y;

  var p_id: array<vec4f, C4>;
  var p_sx: array<vec4f, C4>;
  var p_sy: array<vec4f, C4>;
  var p_lap: array<vec4f, C4>;
  for (var q = 0u; q < C4; q++) {
    // aRC: row R (0 = up), column C (0 = left) of the 3x3 neighbourhood.
    let a00 = cell(xl, yu, q);
    let a01 = cell(x, yu, q);
    let a02 = cell(xr, yu, q);
    let a10 = cell(xl, y, q);
    let a11 = cell(x, y, q);
    let a12 = cell(xr, y, q);
    let a20 = cell(xl, yd, q);
    let a21 = cell(x, yd, q);
    let a22 = cell(xr, yd, q);
    let corners = a00 + a02 + a20 + a22;
    // sobel_x = [[-1,0,1],[-2,0,2],[-1,0,1]], sobel_y its transpose (cross-correlation).
    let sx = (a02 - a00) + 2.0 * (a12 - a10) + (a22 - a20);
    let sy = (a20 - a00) + 2.0 * (a21 - a01) + (a22 - a02);
    // lap_x = [[.5,-1,.5],[3,-6,3],[.5,-1,.5]], lap_y its transpose.
    let lap_x = 0.5 * corners - (a01 + a21) + 3.0 * (a10 + a12) - 6.0 * a11;
    let lap_y = 0.5 * corners - (a10 + a12) + 3.0 * (a01 + a21) - 6.0 * a11;
    p_id[q] = a11;
    p_sx[q] = sx * inv.x;
    p_sy[q] = sy * inv.y;
    p_lap[q] = lap_x * inv_dx2 + lap_y * inv_dy2;
  }

  var acc: array<vec4f, C4>;
  for (var j = 0u; j < HIDDEN; j++) {
    var hj = b1[j];
    for (var q = 0u; q < C4; q++) {
      let base = (j * C4 + q) * 4u;
      hj += dot(w1[base], p_id[q]) + dot(w1[base + 1u], p_sx[q]) + dot(w1[base + 2u], p_sy[q]) + dot(w1[base + 3u], p_lap[q]);
    }
    hj = max(hj, 0.0);
    for (var q = 0u; q < C4; q++) {
      acc[q] += w2t[j * C4 + q] * hj;
    }
  }
  let out = (y * w + x) * C4;
  for (var q = 0u; q < C4; q++) {
    k_out[out + q] = acc[q];
  }
}
