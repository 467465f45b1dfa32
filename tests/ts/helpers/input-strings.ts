import fc from 'fast-check';

// The strings the property tests feed the input grammars (the demo's query string, the widget's
// attributes; tests/ts/input-properties.test.ts and tests/e2e/widget-properties.spec.ts):
// numbers in and out of range, blanks, names, junk.

export const inputString = fc.oneof(
  fc.string(),
  fc.constantFrom('', ' ', '0', '1', '-1', '1e309', 'NaN', 'Infinity', '0x10', '1.5', '64', '65', '4294967296', 'rgb', 'auto', 'cpu', 'webgpu', 'rk4', 'dopri5', 'polar'),
  fc.double().map(String),
  fc.integer({ min: -10, max: 300 }).map(String),
);
