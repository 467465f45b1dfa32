// The check of docs/method.md's sign convention that needs no fixture: turning the perception by
// theta turns the grown texture counter-clockwise on the screen (x right, y down), so a run with
// theta = pi/2 from a state turned a quarter turn is the plain run turned the same way. With the
// cell centre p relative to the grid centre, the rotated model at p reads the plain model at
// R(theta) p, R(pi/2) (X, Y) = (-Y, X); on an N x N grid that is the index map (x, y) -> (N-1-y, x).

/** s(x, y) = u(N - 1 - y, x) for each channel of a C x N x N state u. */
export function quarterTurn(u: Float32Array, channels: number, n: number): Float32Array {
  const plane = n * n;
  const out = new Float32Array(u.length);
  for (let c = 0; c < channels; c++) {
    for (let y = 0; y < n; y++) {
      for (let x = 0; x < n; x++) out[c * plane + y * n + x] = u[c * plane + x * n + (n - 1 - y)] ?? Number.NaN;
    }
  }
  return out;
}
