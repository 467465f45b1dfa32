// The seeded initial state of docs/noise.md, bit for bit: u32 arithmetic wraps, the
// u32 -> f32 conversion of a 24-bit value and the 2^-24 scale are exact, u - 0.5 is
// exact, so the product with noise_level is the only rounding.

override WG_X: u32 = 8u;
override WG_Y: u32 = 8u;
// Model facts, set by the pipeline (src/gpu/shader-source.ts): channels, and vec4 quads
// per cell, ceil(CHANNELS / 4).
override CHANNELS: u32;
override C4: u32;

struct SeedParams {
  width: u32,
  height: u32,
  seed: u32,
  noise_level: f32,
}

@group(0) @binding(0) var<uniform> params: SeedParams;
@group(0) @binding(1) var<storage, read_write> state: array<vec4f>;

fn pcg(v: u32) -> u32 {
  let s = v * 747796405u + 2891336453u;
  let word = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
  return (word >> 22u) ^ word;
}

@compute @workgroup_size(WG_X, WG_Y)
fn main(@builtin(global_invocation_id) gid: vec3u) {
  if (gid.x >= params.width || gid.y >= params.height) {
    return;
  }
  let cell = gid.y * params.width + gid.x;
  let seed_hash = pcg(params.seed);
  for (var q = 0u; q < C4; q++) {
    var v = vec4f(0.0);
    for (var i = 0u; i < 4u; i++) {
      let c = q * 4u + i;
      if (c < CHANNELS) {
        let bits = pcg(cell * CHANNELS + c + seed_hash);
        let u = f32(bits >> 8u) * 5.9604644775390625e-8;
        v[i] = (u - 0.5) * params.noise_level;
      }
    }
    state[cell * C4 + q] = v;
  }
}
