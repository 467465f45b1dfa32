// The update field f(s) = W2 . relu(W1 . perc(s) + b1), perception and MLP fused, one
// invocation per cell. CHANNELS, C4 (= ceil(CHANNELS / 4)), HIDDEN and the model's
// Laplacian split LAP_CORNER, LAP_ACROSS, LAP_ALONG, LAP_CENTRE are `const`s
// prepended by the pipeline builder (src/gpu/shader-source.ts), which also expands the
// `//@unroll q` ... `//@end` blocks once per channel quad, writing the quad index for
// {q}. Unrolled registers instead of private arrays indexed in a loop make the kernel
// about 2x faster on SwiftShader, which spills such arrays to memory.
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

  //@unroll q
  // aRC: row R (0 = up), column C (0 = left) of the 3x3 neighbourhood of quad {q}.
  let a00_{q} = cell(xl, yu, {q}u);
  let a01_{q} = cell(x, yu, {q}u);
  let a02_{q} = cell(xr, yu, {q}u);
  let a10_{q} = cell(xl, y, {q}u);
  let a11_{q} = cell(x, y, {q}u);
  let a12_{q} = cell(xr, y, {q}u);
  let a20_{q} = cell(xl, yd, {q}u);
  let a21_{q} = cell(x, yd, {q}u);
  let a22_{q} = cell(xr, yd, {q}u);
  let corners_{q} = a00_{q} + a02_{q} + a20_{q} + a22_{q};
  // sobel_x = [[-1,0,1],[-2,0,2],[-1,0,1]], sobel_y its transpose (cross-correlation).
  let sx_{q} = ((a02_{q} - a00_{q}) + 2.0 * (a12_{q} - a10_{q}) + (a22_{q} - a20_{q})) * inv.x;
  let sy_{q} = ((a20_{q} - a00_{q}) + 2.0 * (a21_{q} - a01_{q}) + (a22_{q} - a02_{q})) * inv.y;
  // lap_x = [[CORNER, ACROSS, CORNER], [ALONG, CENTRE, ALONG], [CORNER, ACROSS, CORNER]], lap_y its
  // transpose: [[.5,-1,.5],[3,-6,3],[.5,-1,.5]] (separable) or [[.5,0,.5],[2,-6,2],[.5,0,.5]] (noise-nca).
  let lap_x_{q} = LAP_CORNER * corners_{q} + LAP_ACROSS * (a01_{q} + a21_{q}) + LAP_ALONG * (a10_{q} + a12_{q}) + LAP_CENTRE * a11_{q};
  let lap_y_{q} = LAP_CORNER * corners_{q} + LAP_ACROSS * (a10_{q} + a12_{q}) + LAP_ALONG * (a01_{q} + a21_{q}) + LAP_CENTRE * a11_{q};
  let lap_{q} = lap_x_{q} * inv_dx2 + lap_y_{q} * inv_dy2;
  var acc_{q} = vec4f(0.0);
  //@end

  for (var j = 0u; j < HIDDEN; j++) {
    var hj = b1[j];
    let row = j * C4 * 4u;
    //@unroll q
    hj += dot(w1[row + {q}u * 4u], a11_{q}) + dot(w1[row + {q}u * 4u + 1u], sx_{q}) + dot(w1[row + {q}u * 4u + 2u], sy_{q}) + dot(w1[row + {q}u * 4u + 3u], lap_{q});
    //@end
    hj = max(hj, 0.0);
    //@unroll q
    acc_{q} += w2t[j * C4 + {q}u] * hj;
    //@end
  }
  let out = (y * w + x) * C4;
  //@unroll q
  k_out[out + {q}u] = acc_{q};
  //@end
}
