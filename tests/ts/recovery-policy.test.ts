import { describe, expect, it } from 'vitest';
import { DEFAULT_RECOVERY_POLICY, delayBefore, LossBudget } from '../../src/host/recovery-policy.js';

// How many times a host tries WebGPU again after device losses (src/host/recovery-policy.ts).

describe('loss budget', () => {
  const policy = { gpuAttempts: 3, delaysMs: [0, 250, 1000], maxLosses: 3, windowMs: 60_000 };

  it('the first losses get WebGPU attempts; one loss too many in the window goes to the CPU', () => {
    const b = new LossBudget(policy);
    expect(b.record(0).gpuAttempts).toBe(3);
    expect(b.record(1000).gpuAttempts).toBe(3);
    expect(b.record(2000).gpuAttempts).toBe(3);
    expect(b.record(3000).gpuAttempts).toBe(0);
    expect(b.record(4000).gpuAttempts).toBe(0);
    expect(b.losses).toBe(5);
  });

  it('losses older than the window are forgotten', () => {
    const b = new LossBudget(policy);
    for (const t of [0, 10, 20]) b.record(t);
    // 60 s after the first three, a loss counts alone.
    expect(b.record(60_020).gpuAttempts).toBe(3);
    expect(b.losses).toBe(1);
  });

  it('delays: one per attempt, the last repeats', () => {
    const plan = new LossBudget(policy).record(0);
    expect([0, 1, 2, 3, 7].map((i) => delayBefore(plan, i))).toEqual([0, 250, 1000, 1000, 1000]);
    expect(delayBefore({ gpuAttempts: 2, delaysMs: [] }, 1)).toBe(0);
  });

  it('the default policy is bounded', () => {
    const b = new LossBudget();
    let attempts = 0;
    for (let t = 0; t < 100; t++) attempts += b.record(t).gpuAttempts;
    expect(attempts).toBe(DEFAULT_RECOVERY_POLICY.maxLosses * DEFAULT_RECOVERY_POLICY.gpuAttempts);
  });
});
