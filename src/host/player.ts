import type { DeviceLostEvent, DivergedEvent, EngineOptions, RenderView } from '../engine/engine.js';
import { Emitter } from '../engine/events.js';
import { DeviceLostError } from '../errors.js';
import { defaultGpu } from '../gpu/device.js';
import type { LoadedModel } from '../load/load.js';
import { type BackendChoice, forgetFailedProbe } from './backend.js';
import { type AnyEngine, createEngine, startEngine } from './factory.js';
import { Lane, type PlayerCanvas, type PlayerLane } from './player-lane.js';
import { browserFrames, type DivergencePolicy, type FrameScheduler, type PlayerEvents, type PlayerOptions, type PlayerState } from './player-types.js';
import { type Recovered, recreateEngine } from './recover.js';
import { LossBudget } from './recovery-policy.js';
import { TimePacer } from './time-pacer.js';

// The host of a model's engines, written once for every page: the demo (one or two lanes
// side by side) and <noise-nca> (one lane) are UI around it. It owns the engines' lifetime,
// one work queue for everything that touches them, the frame loop (steps per frame, a stop
// step, pausing, visibility), divergence (stop the lane, or restart every lane), and
// recovery after a device loss with one behaviour: each lost lane gets a new engine (a
// fresh WebGPU device within the loss budget, else the CPU engine) with the settings the
// host holds now, and continues from the state last read back from it when there is one of
// the same seed, else restarts from the seed. Its options and events: player-types.ts.

export class Player<C extends PlayerCanvas = PlayerCanvas> {
  private readonly events = new Emitter<PlayerEvents>();
  private lanesNow: Lane<C>[] = [];
  private chain: Promise<void> = Promise.resolve();
  private pending = 0;
  private frame: number | undefined;
  private stepping = false;
  private recoveryQueued = false;
  private lastCheckpoint = 0;
  private checkpointTimer: ReturnType<typeof setInterval> | undefined;
  private readonly frames: FrameScheduler;
  private readonly losses: LossBudget;
  private readonly gpu: GPU | undefined;
  private doneAt = -1;
  state: PlayerState = 'loading';
  choice: BackendChoice | undefined;
  /** Recoveries finished. */
  recoveries = 0;
  playing = true;
  visible = true;
  stepsPerFrame: number;
  /** Simulated time units per wall-clock second (lane 0's step size sets the steps, time-pacer.ts); undefined: stepsPerFrame steps every frame. */
  timeRate: number | undefined;
  private readonly pacer = new TimePacer();
  maxSteps: number | undefined;
  private policy: DivergencePolicy;
  view: RenderView;

  constructor(
    readonly loaded: LoadedModel,
    private readonly options: PlayerOptions<C>,
  ) {
    this.frames = options.frames ?? browserFrames;
    this.losses = options.losses ?? new LossBudget();
    this.gpu = options.gpu ?? defaultGpu();
    this.stepsPerFrame = options.stepsPerFrame ?? 1;
    this.maxSteps = options.maxSteps;
    this.policy = options.divergence ?? 'stop';
    this.view = options.view ?? { kind: 'rgb' };
  }

  on<K extends keyof PlayerEvents>(type: K, listener: (event: PlayerEvents[K]) => void): () => void {
    return this.events.on(type, listener);
  }

  get divergence(): DivergencePolicy {
    return this.policy;
  }

  /** Turning to 'reset' while a lane is diverged restarts every lane at once. */
  set divergence(policy: DivergencePolicy) {
    const was = this.policy;
    this.policy = policy;
    if (policy === 'reset' && was !== 'reset' && this.lanesNow.some((l) => l.diverged)) void this.reset();
    else this.kick();
  }

  get lanes(): readonly PlayerLane<C>[] {
    return this.lanesNow;
  }

  /** A lane waits for its recovery. */
  get lost(): boolean {
    return this.lanesNow.some((l) => l.lost);
  }

  get destroyed(): boolean {
    return this.state === 'destroyed';
  }

  /**
   * Builds one engine per lane on one backend and starts the loop. Rejects with the typed
   * error of a failed start (the Player is then in 'error'); resolves without building
   * when destroyed meanwhile.
   */
  async start(): Promise<void> {
    // A start asks WebGPU again: a device that could not be had (after a loss) may be back.
    if (this.gpu && this.options.backend !== 'cpu') forgetFailedProbe(this.gpu);
    const built: Lane<C>[] = [];
    const gpu = this.gpu ? { gpu: this.gpu } : {};
    try {
      // Lane 0 decides the backend ('auto' falls through to the other engine when one cannot start); the others follow it.
      const first = this.options.engineOptions(0);
      // A Player destroyed meanwhile mounts nothing: the engine goes at once.
      const keep = (i: number, engine: AnyEngine, opts: EngineOptions): void => {
        if (this.destroyed) {
          engine.destroy();
          throw new Error('destroyed while starting');
        }
        built.push(this.mountLane(i, engine, opts));
      };
      const started = await startEngine(this.loaded, { ...first, backend: this.options.backend ?? 'auto', ...gpu });
      keep(0, started.engine, first);
      for (let i = 1; i < (this.options.lanes ?? 1); i++) {
        const opts = this.options.engineOptions(i);
        keep(i, await createEngine(this.loaded, { ...opts, backend: started.choice.backend, ...gpu }), opts);
      }
      this.choice = started.choice;
    } catch (e) {
      for (const l of built) l.engine.destroy();
      if (this.destroyed) return;
      this.state = 'error';
      throw e;
    }
    this.lanesNow = built;
    this.state = 'running';
    this.lastCheckpoint = performance.now();
    // Only WebGPU lanes are read back (a CPU engine loses no device). Checked four times a
    // period, so a paused lane is read back at most 1.25 periods after its last change.
    if (this.choice.backend === 'webgpu') {
      const period = this.options.checkpointMs ?? 3000;
      this.checkpointTimer = setInterval(() => this.checkpointWhenIdle(), Math.max(100, period / 4));
    }
    this.render();
    this.events.emit('ready', { backend: this.choice.backend, reason: this.choice.reason, recovered: false, restoredStep: undefined });
    this.kick();
  }

  /** Runs the host's work on the engines after everything queued before it; a failure other than a device loss is an 'error' event. */
  run(work: () => Promise<void> | void): Promise<void> {
    this.pending++;
    this.chain = this.chain
      .then(work)
      .catch((e: unknown) => this.failed(e))
      .finally(() => {
        this.pending--;
      });
    return this.chain;
  }

  /** Resolves once the work queued so far is done. */
  idle(): Promise<void> {
    return this.chain;
  }

  play(): void {
    this.playing = true;
    this.kick();
  }

  pause(): void {
    this.playing = false;
    this.cancelFrame();
  }

  setVisible(visible: boolean): void {
    this.visible = visible;
    if (visible) this.kick();
    else this.cancelFrame();
  }

  /** Steps and frame settings changed (stepsPerFrame, maxSteps, playing): the loop follows. */
  kick(): void {
    if (this.frame !== undefined || this.stepping || !this.wantsFrame()) return;
    this.frame = this.frames.request(() => {
      this.frame = undefined;
      this.tick();
    });
  }

  /**
   * The host's settings changed: every lane gets what changed in its engineOptions at once
   * (EngineConfigError for a bad value), and a lane whose seed changed, or that was
   * diverged, restarts from its seed. A lost lane gets them when it is recovered.
   */
  configure(): void {
    for (const lane of this.lanesNow) {
      if (lane.lost) continue;
      const { restart, blend } = lane.apply(this.options.engineOptions(lane.index));
      if (blend) void this.run(() => blend);
      if (restart) void this.run(() => this.restartLane(lane));
    }
    this.kick();
  }

  /** Every lane back to its seed's noise, with the settings (and seed) the host holds now; after a failed frame, a retry. */
  reset(): Promise<void> {
    const done = this.run(async () => {
      if (this.state === 'error' && this.lanesNow.length > 0 && !this.lost) this.state = 'running';
      for (const lane of this.lanesNow) {
        if (lane.lost) continue;
        await lane.apply(this.options.engineOptions(lane.index)).blend;
        await this.restartLane(lane);
      }
      this.render();
    });
    this.doneAt = -1;
    this.kick();
    return done;
  }

  /** Lane `index` back to its seed's noise (a click on a diverged panel); the other lanes run on. */
  restart(index: number): Promise<void> {
    const lane = this.lanesNow[index];
    if (lane === undefined) return Promise.reject(new RangeError(`no lane ${index}: the player has ${this.lanesNow.length}`));
    const done = this.run(() => this.restartLane(lane));
    // The stop step counts lane 0's steps: its restart lets the run reach it again.
    if (index === 0) this.doneAt = -1;
    return done;
  }

  /** n steps on every running lane, then a render (what a frame does, outside the loop and its stop step). */
  step(n: number): Promise<void> {
    return this.run(async () => {
      await this.stepLanes(n);
      this.render();
    });
  }

  /** The host changed the state without a step (a brush stroke): the next read-back is due. */
  markEdited(): void {
    for (const l of this.lanesNow) l.edits++;
  }

  /** Draws every lane with the current view. */
  render(): void {
    for (const l of this.lanesNow) l.render(this.view);
    this.events.emit('render', { steps: this.lanesNow[0]?.steps ?? 0 });
  }

  /** Stops the loop and frees every engine; idempotent. */
  destroy(): void {
    if (this.destroyed) return;
    this.state = 'destroyed';
    this.cancelFrame();
    clearInterval(this.checkpointTimer);
    for (const l of this.lanesNow) l.engine.destroy();
    this.events.clear();
  }

  private mountLane(i: number, engine: AnyEngine, opts: EngineOptions): Lane<C> {
    const lane = new Lane<C>(i, engine, this.options.mount?.(i, engine), opts);
    engine.on('diverged', (e) => this.diverged(lane, e));
    engine.on('devicelost', (e) => this.deviceLost(lane, e));
    engine.on('gpuerror', (e) => {
      if (this.lanesNow[i] === lane) this.events.emit('gpuerror', e);
    });
    return lane;
  }

  private failed(e: unknown): void {
    // Work queued on an engine that was lost fails with DeviceLostError; the devicelost
    // event has said so, and the recovery follows.
    if (this.destroyed || e instanceof DeviceLostError || this.lost) return;
    this.events.emit('error', { error: e });
  }

  private async restartLane(lane: Lane<C>): Promise<void> {
    if (this.lanesNow[lane.index] !== lane || lane.lost) return;
    await lane.restart();
    this.render();
    // A lane that was diverged (or past the stop step) runs again.
    this.kick();
  }

  private wantsFrame(): boolean {
    if (this.state !== 'running' || !this.playing || !this.visible || this.lost) return false;
    if (this.divergence === 'stop' && this.lanesNow.every((l) => l.diverged)) return false;
    return this.maxSteps === undefined || (this.lanesNow[0]?.steps ?? 0) < this.maxSteps;
  }

  private cancelFrame(): void {
    if (this.frame !== undefined) this.frames.cancel(this.frame);
    this.frame = undefined;
  }

  private tick(): void {
    if (!this.wantsFrame() || this.stepping) return;
    // The host's work goes first; the loop asks again next frame.
    if (this.pending > 0) {
      this.kick();
      return;
    }
    this.stepping = true;
    void this.run(async () => {
      try {
        await this.frameWork();
      } catch (e) {
        // A frame that fails for any reason but a device loss stops the loop: the host shows the error.
        if (!(e instanceof DeviceLostError) && !this.lost && !this.destroyed) this.state = 'error';
        throw e;
      }
    }).finally(() => {
      this.stepping = false;
      this.kick();
    });
  }

  /** One frame: a read-back when due, steps per frame up to the stop step, a render. */
  private async frameWork(): Promise<void> {
    if (this.checkpointDue()) await this.takeCheckpoints();
    const first = this.lanesNow[0];
    const max = this.maxSteps;
    const per = this.frameSteps();
    const n = max === undefined || !first ? per : Math.min(per, max - first.steps);
    if (n > 0) {
      await this.stepLanes(n);
      this.render();
      this.events.emit('frame', { steps: n });
    }
    const steps = this.lanesNow[0]?.steps ?? 0;
    if (max !== undefined && steps >= max && this.doneAt !== steps) {
      this.doneAt = steps;
      this.events.emit('done', { steps });
    }
  }

  /** This frame's steps: stepsPerFrame, or what keeps simulated time at timeRate. */
  private frameSteps(): number {
    if (this.timeRate === undefined) return this.stepsPerFrame;
    const engine = this.lanesNow[0]?.engine;
    const dt = engine?.dt;
    // A per-cell dt map paces by its mean step.
    const fixed = typeof dt === 'number' || dt === undefined ? dt : dt.reduce((a, b) => a + b, 0) / Math.max(1, dt.length);
    const step = engine?.adaptive ? engine.adaptive.dt : fixed;
    // Before an adaptive solver's first accepted step its dt is unknown: 1 is its first try.
    return this.pacer.next(performance.now(), this.timeRate, step !== undefined && step > 0 && Number.isFinite(step) ? step : 1);
  }

  private async stepLanes(n: number): Promise<void> {
    const running = this.lanesNow.filter((l) => !l.lost && !(this.divergence === 'stop' && l.diverged));
    await Promise.all(running.map((l) => l.engine.step(n)));
  }

  private diverged(lane: Lane<C>, e: DivergedEvent): void {
    if (this.lanesNow[lane.index] !== lane) return;
    lane.diverged = { ...e, step: lane.stepBase + e.step };
    this.events.emit('diverged', { ...lane.diverged, lane: lane.index });
    if (this.divergence === 'reset') void this.reset();
  }

  private checkpointDue(): boolean {
    if (performance.now() - this.lastCheckpoint < (this.options.checkpointMs ?? 3000)) return false;
    return this.lanesNow.some((l) => l.engine.backend === 'webgpu' && !l.lost && l.changed());
  }

  /** Paused or stopped, the loop takes no read-backs: a timer does, when nothing else waits. */
  private checkpointWhenIdle(): void {
    if (this.pending > 0 || this.state !== 'running' || !this.checkpointDue()) return;
    void this.run(() => this.takeCheckpoints());
  }

  private async takeCheckpoints(): Promise<void> {
    this.lastCheckpoint = performance.now();
    for (const l of this.lanesNow) if (l.engine.backend === 'webgpu' && !l.lost && l.changed()) await l.readBack();
  }

  private deviceLost(lane: Lane<C>, e: DeviceLostEvent): void {
    if (this.destroyed || this.lanesNow[lane.index] !== lane) return;
    // The lanes share one device (src/host/backend.ts): every WebGPU lane went with it.
    for (const l of this.lanesNow) if (l.engine.backend === 'webgpu') l.lost = true;
    lane.lost = true;
    if (this.recoveryQueued) return;
    this.recoveryQueued = true;
    this.state = 'recovering';
    this.cancelFrame();
    this.events.emit('devicelost', e);
    void this.run(() => this.recover());
  }

  private async recover(): Promise<void> {
    // From here on a new loss queues another recovery.
    this.recoveryQueued = false;
    let plan = this.losses.record(performance.now());
    const results: Recovered[] = [];
    let restored = false;
    try {
      for (const old of [...this.lanesNow]) {
        if (!old.lost) continue;
        const opts = this.options.engineOptions(old.index);
        const r = await recreateEngine(this.loaded, this.gpu ? { ...opts, gpu: this.gpu } : opts, plan);
        if (this.destroyed) {
          r.engine.destroy();
          return;
        }
        // The lanes of one Player stay on one backend.
        if (r.fellBack) plan = { ...plan, gpuAttempts: 0 };
        const next = this.mountLane(old.index, r.engine, opts);
        this.lanesNow[old.index] = next;
        old.engine.destroy();
        restored = (await next.restoreFrom(old)) || restored;
        results.push(r);
      }
    } catch (e) {
      if (this.destroyed) return;
      this.state = 'error';
      this.events.emit('error', { error: e });
      return;
    }
    const first = results[0];
    if (!first) return;
    this.recoveries++;
    this.choice = { backend: first.fellBack ? 'cpu' : 'webgpu', reason: first.reason };
    this.state = 'running';
    // Settings the host changed while the new engines were being built.
    this.configure();
    this.render();
    this.events.emit('ready', { backend: this.choice.backend, reason: first.reason, recovered: true, restoredStep: restored ? this.lanesNow[0]?.steps : undefined });
    this.kick();
  }
}
