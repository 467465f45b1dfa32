// Draws the state to a render target: RGB = s[0:3] + 0.5, or one channel as grey
// s[c] + 0.5, clamped to [0, 1]; nearest-cell sampling.

// Model fact, set by the pipeline (src/gpu/shader-source.ts): vec4 quads per cell, ceil(C / 4).
override C4: u32;

struct RenderParams {
  width: u32,
  height: u32,
  // 0: RGB from channels 0..2; 1: grey from `channel`.
  mode: u32,
  channel: u32,
  target_width: f32,
  target_height: f32,
  _pad0: u32,
  _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: RenderParams;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
  // One triangle covering the viewport.
  let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
  return vec4f(p * 2.0 - 1.0, 0.0, 1.0);
}

fn channel_value(cell: u32, c: u32) -> f32 {
  return state[cell * C4 + c / 4u][c % 4u];
}

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
  let gx = min(u32(pos.x * f32(params.width) / params.target_width), params.width - 1u);
  let gy = min(u32(pos.y * f32(params.height) / params.target_height), params.height - 1u);
  let cell = gy * params.width + gx;
  var rgb: vec3f;
  if (params.mode == 0u) {
    rgb = state[cell * C4].xyz;
  } else {
    rgb = vec3f(channel_value(cell, params.channel));
  }
  return vec4f(clamp(rgb + 0.5, vec3f(0.0), vec3f(1.0)), 1.0);
}
