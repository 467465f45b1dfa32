import { DEFAULT_BLEND_AMOUNT, type DivergedEvent, type EngineOptions, type RenderView } from '../engine/engine.js';
import type { ScalarOrMap } from '../engine/params.js';
import { DEFAULT_TOLERANCE } from '../solvers/controller.js';
import type { AnyEngine } from './factory.js';

// One engine of a Player with what the Player keeps around it: its canvas, the steps it
// inherited from a restored state, its divergence, its last read-back state, and the
// options it was last given (so a change of settings touches only what changed).

/** Where a lane draws: a canvas of the page, or an OffscreenCanvas. */
export type PlayerCanvas = HTMLCanvasElement | OffscreenCanvas;

/** A state read back from a lane's engine: what a recovery after a device loss restores. */
export interface Checkpoint {
  readonly state: Float32Array;
  /** The lane's step count when it was read. */
  readonly steps: number;
  /** The lane's edit count when it was read (an edit changes the state without a step). */
  readonly edits: number;
  /** The seed the state grew from: a state of another seed is not restored. */
  readonly seed: number;
}

/** What a host sees of a lane; C is the kind of canvas its host mounts. */
export interface PlayerLane<C extends PlayerCanvas = PlayerCanvas> {
  readonly index: number;
  readonly engine: AnyEngine;
  readonly canvas: C | undefined;
  /** Steps since the seed, across a recovery that restored a read-back state. */
  readonly steps: number;
  /** Set when the lane diverged (its step counted since the seed); cleared by a restart. */
  readonly diverged: DivergedEvent | undefined;
  /** The engine's device was lost; the lane waits for its recovery and is not stepped. */
  readonly lost: boolean;
  /** The last state read back (WebGPU lanes, every few seconds while it changes). */
  readonly checkpoint: Checkpoint | undefined;
}

function sameValue(a: ScalarOrMap | undefined, b: ScalarOrMap | undefined): boolean {
  if (a === b) return true;
  if (typeof a !== 'object' || typeof b !== 'object' || a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) return false;
  return true;
}

/** What Lane.apply did: whether the lane must restart from its seed, and a blend partner being installed. */
export interface Applied {
  readonly restart: boolean;
  /** setBlend's promise when the partner changed (the host waits on it and reports its failure). */
  readonly blend: Promise<void> | undefined;
}

const toleranceKey = (o: EngineOptions): string => JSON.stringify({ ...DEFAULT_TOLERANCE, ...o.tolerance });

export class Lane<C extends PlayerCanvas = PlayerCanvas> implements PlayerLane<C> {
  stepBase = 0;
  diverged: DivergedEvent | undefined;
  lost = false;
  checkpoint: Checkpoint | undefined;
  edits = 0;

  constructor(
    readonly index: number,
    readonly engine: AnyEngine,
    readonly canvas: C | undefined,
    private applied: EngineOptions,
  ) {}

  get steps(): number {
    return this.stepBase + this.engine.steps;
  }

  get seed(): number {
    return this.applied.seed ?? 0;
  }

  /**
   * Gives the engine what changed in `next` (solver, dt, tolerance, spacing, angle, blend; the
   * engine validates each at once and throws EngineConfigError). `restart` is set when the lane
   * must restart from its seed: the seed changed, or a setting changed while it was diverged (a
   * diverged state is garbage under any solver).
   */
  apply(next: EngineOptions): Applied {
    const e = this.engine;
    const prev = this.applied;
    if (next.width !== prev.width || next.height !== prev.height) throw new Error('a lane keeps its grid size: a new size needs a new Player');
    let changed = false;
    if (next.solver !== undefined && next.solver !== e.solver) {
      e.setSolver(next.solver);
      changed = true;
    }
    if (!sameValue(next.dt, prev.dt)) {
      e.setDt(next.dt ?? 1);
      changed = true;
    }
    if (toleranceKey(next) !== toleranceKey(prev)) {
      e.setTolerance({ ...DEFAULT_TOLERANCE, ...next.tolerance });
      changed = true;
    }
    if (!sameValue(next.dx, prev.dx) || !sameValue(next.dy, prev.dy)) {
      e.setSpacing(next.dx ?? 1, next.dy ?? 1);
      changed = true;
    }
    if (!sameValue(next.angle, prev.angle)) {
      e.setAngle(next.angle ?? 0);
      changed = true;
    }
    let blend: Promise<void> | undefined;
    const [was, now] = [prev.blend, next.blend];
    if (now?.model !== was?.model) {
      blend = e.setBlend(now ?? null);
      changed = true;
    } else if (now && !sameValue(now.amount ?? DEFAULT_BLEND_AMOUNT, was?.amount ?? DEFAULT_BLEND_AMOUNT)) {
      e.setBlendAmount(now.amount ?? DEFAULT_BLEND_AMOUNT);
      changed = true;
    }
    const reseed = (next.seed ?? 0) !== this.seed;
    this.applied = next;
    return { restart: reseed || (changed && this.diverged !== undefined), blend };
  }

  /** Back to the seed's noise: step count, divergence and read-back state cleared. */
  async restart(): Promise<void> {
    await this.engine.reset(this.seed);
    this.stepBase = 0;
    this.diverged = undefined;
    this.checkpoint = undefined;
  }

  /** True when the state changed since the last read-back. */
  changed(): boolean {
    const c = this.checkpoint;
    return !c || c.steps !== this.steps || c.edits !== this.edits;
  }

  async readBack(): Promise<void> {
    const steps = this.steps;
    const edits = this.edits;
    this.checkpoint = { state: await this.engine.readState(), steps, edits, seed: this.seed };
  }

  /**
   * Continues from the lost lane's last read-back state when it fits this engine and grew
   * from this lane's seed; otherwise the lane starts from the seed, as built. Returns whether
   * it restored.
   */
  async restoreFrom(lost: Lane<C>): Promise<boolean> {
    const c = lost.checkpoint;
    const e = this.engine;
    if (!c || c.seed !== this.seed || c.state.length !== e.channels * e.width * e.height) return false;
    await e.writeState(c.state);
    this.stepBase = c.steps;
    this.edits = c.edits;
    this.checkpoint = c;
    this.diverged = lost.diverged;
    return true;
  }

  render(view: RenderView): void {
    if (this.canvas && !this.lost && !this.engine.destroyed) this.engine.render(this.canvas, view);
  }
}
