// How hard a host tries to get WebGPU back after its device was lost: a few attempts at a
// fresh device per loss, and only a few losses in a while. A device that keeps being lost
// (a driver reset loop, a GPU process that crashes) would otherwise turn recovery into a
// loop of its own; past the budget the host goes to the CPU engine at once.

export interface RecoveryPolicy {
  /** WebGPU attempts (a fresh shared device each) for one loss, before the CPU engine. */
  readonly gpuAttempts: number;
  /** Milliseconds to wait before attempt i; the last value repeats. */
  readonly delaysMs: readonly number[];
  /** WebGPU is tried again after at most this many losses within `windowMs`; a further loss goes to the CPU. */
  readonly maxLosses: number;
  readonly windowMs: number;
}

// A device lost once (a tab in the background, a driver update) comes back at once; three
// attempts over about a second cover a GPU process restart; three losses a minute is not
// a GPU worth returning to.
export const DEFAULT_RECOVERY_POLICY: RecoveryPolicy = { gpuAttempts: 3, delaysMs: [0, 250, 1000], maxLosses: 3, windowMs: 60_000 };

/** What one recovery does: how many WebGPU attempts, and the wait before each. */
export interface RecoveryPlan {
  readonly gpuAttempts: number;
  readonly delaysMs: readonly number[];
}

/** Wait before attempt `i` (0-based) of a plan. */
export function delayBefore(plan: RecoveryPlan, i: number): number {
  const d = plan.delaysMs;
  return d.length === 0 ? 0 : (d[Math.min(i, d.length - 1)] ?? 0);
}

/** Counts a host's device losses and says what each recovery may try. */
export class LossBudget {
  private readonly times: number[] = [];

  constructor(private readonly policy: RecoveryPolicy = DEFAULT_RECOVERY_POLICY) {}

  /** Records a loss at `now` (ms) and returns the plan for its recovery. */
  record(now: number): RecoveryPlan {
    this.times.push(now);
    while (this.times.length > 0 && now - (this.times[0] ?? now) >= this.policy.windowMs) this.times.shift();
    const gpuAttempts = this.times.length > this.policy.maxLosses ? 0 : this.policy.gpuAttempts;
    return { gpuAttempts, delaysMs: this.policy.delaysMs };
  }

  /** Losses counted in the current window. */
  get losses(): number {
    return this.times.length;
  }
}
