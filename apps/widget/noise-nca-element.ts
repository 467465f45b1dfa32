import { chooseBackend } from '../../src/backend.js';
import { defaultSolver } from '../../src/engine-core.js';
import { type AnyEngine, createEngine } from '../../src/factory.js';
import { loadModel } from '../../src/load.js';
import type { SolverName } from '../../src/tableaux.js';
import { parseAttributes, WIDGET_ATTRIBUTES, type WidgetConfig } from './attributes.js';

// <noise-nca src=".../model.json" solver="rk4" dt="0.5" seed="7" size="128">
//
// Grows the model's texture from noise. Attributes are validated (console error plus a
// visible error state); the engine is freed when the element leaves the document; it
// steps only while on screen; every instance on a page shares one GPUDevice.

export type WidgetState = 'idle' | 'loading' | 'running' | 'paused' | 'diverged' | 'error' | 'destroyed';

const STYLE = `
:host { display: inline-block; position: relative; width: var(--nca-size, 128px); aspect-ratio: 1; background: #111; vertical-align: top; }
canvas { width: 100%; height: 100%; display: block; image-rendering: pixelated; }
.msg { position: absolute; inset: 0; display: flex; align-items: center; justify-content: center; padding: 6px;
  font: 12px/1.3 system-ui, sans-serif; color: #ddd; text-align: center; box-sizing: border-box; overflow: auto; }
:host([state="error"]) .msg { color: #fff; background: #8b1a1a; }
:host([state="diverged"]) .msg { color: #fff; background: rgba(139, 26, 26, 0.75); cursor: pointer; }
:host([state="running"]) .msg, :host([state="paused"]) .msg { display: none; }
`;

export class NoiseNcaElement extends HTMLElement {
  static readonly observedAttributes = [...WIDGET_ATTRIBUTES];

  private readonly root: ShadowRoot;
  private readonly msg: HTMLDivElement;
  private canvas: HTMLCanvasElement | undefined;
  private current: AnyEngine | undefined;
  private config: WidgetConfig | undefined;
  /** The model's training solver: the one used while no solver attribute is set. */
  private trainedSolver: SolverName = 'euler';
  private generation = 0;
  private visible = false;
  private frame = 0;
  private busy = false;
  private observer: IntersectionObserver | undefined;
  /** Why the engine runs where it does (e.g. "CPU engine ...: no WebGPU"). */
  backendReason = '';

  constructor() {
    super();
    this.root = this.attachShadow({ mode: 'open' });
    const style = document.createElement('style');
    style.textContent = STYLE;
    this.msg = document.createElement('div');
    this.msg.className = 'msg';
    this.msg.part.add('message');
    this.root.append(style, this.msg);
    // A diverged run restarts from its seed on a click.
    this.msg.addEventListener('click', () => {
      if (this.state === 'diverged') this.restart();
    });
  }

  /** The running engine (for tests and hosts that want readState); undefined while loading. */
  get engine(): AnyEngine | undefined {
    return this.current;
  }

  get steps(): number {
    return this.current?.steps ?? 0;
  }

  get state(): WidgetState {
    return (this.getAttribute('state') as WidgetState | null) ?? 'idle';
  }

  /** The validation or load error shown, if any. */
  get error(): string | undefined {
    return this.state === 'error' ? (this.msg.textContent ?? '') : undefined;
  }

  connectedCallback(): void {
    this.observer = new IntersectionObserver((entries) => {
      for (const e of entries) this.visible = e.isIntersecting;
      this.kick();
    });
    this.observer.observe(this);
    void this.rebuild();
  }

  disconnectedCallback(): void {
    this.observer?.disconnect();
    this.observer = undefined;
    this.teardown();
    this.setState('destroyed', '');
  }

  attributeChangedCallback(name: string, old: string | null, value: string | null): void {
    if (!this.isConnected || old === value) return;
    const parsed = parseAttributes((n) => this.getAttribute(n));
    const engine = this.current;
    const prev = this.config;
    if (parsed.ok && engine && prev && !engine.destroyed && parsed.config.src === prev.src && parsed.config.size === prev.size && parsed.config.backend === prev.backend) {
      // Cheap changes keep the engine.
      this.config = parsed.config;
      // A removed solver or dt goes back to what the widget starts with when it is absent.
      if (name === 'solver') engine.setSolver(parsed.config.solver ?? this.trainedSolver);
      if (name === 'dt') engine.setDt(parsed.config.dt ?? 1);
      // A diverged state is garbage under any solver: a change restarts it from the seed.
      if (name === 'seed' || this.state === 'diverged') void engine.reset(parsed.config.seed).then(() => this.draw());
      this.setState(parsed.config.paused ? 'paused' : 'running', '');
      this.kick();
      return;
    }
    void this.rebuild();
  }

  private setState(state: WidgetState, message: string): void {
    this.setAttribute('state', state);
    this.msg.textContent = message;
  }

  private fail(message: string): void {
    console.error(`<noise-nca>: ${message}`);
    this.setState('error', message);
    this.dispatchEvent(new CustomEvent('nca-error', { detail: { message } }));
  }

  private teardown(): void {
    this.generation++;
    cancelAnimationFrame(this.frame);
    this.current?.destroy();
    this.current = undefined;
    this.canvas?.remove();
    this.canvas = undefined;
  }

  private async rebuild(): Promise<void> {
    this.teardown();
    const gen = this.generation;
    const parsed = parseAttributes((n) => this.getAttribute(n));
    if (!parsed.ok) {
      this.config = undefined;
      this.fail(`invalid attributes: ${parsed.errors.join('; ')}`);
      return;
    }
    const config = parsed.config;
    this.config = config;
    this.style.setProperty('--nca-size', `${config.size}px`);
    this.setState('loading', 'loading…');
    try {
      const loaded = await loadModel(config.src);
      if (gen !== this.generation) return;
      const choice = await chooseBackend(config.backend);
      if (gen !== this.generation) return;
      this.backendReason = choice.reason;
      // A WebGPU engine runs on the page's shared device and gives it back on destroy().
      const engine = await createEngine(loaded, {
        backend: choice.backend,
        width: config.size,
        height: config.size,
        seed: config.seed,
        ...(config.solver ? { solver: config.solver } : {}),
        dt: config.dt ?? 1,
      });
      if (gen !== this.generation) {
        engine.destroy();
        return;
      }
      this.current = engine;
      this.trainedSolver = defaultSolver(loaded.model);
      engine.on('devicelost', (e) => this.fail(`GPU device lost: ${e.message}`));
      engine.on('diverged', (e) => {
        if (gen !== this.generation) return;
        const why = e.reason === 'nonfinite' ? 'a value became NaN or infinite' : 'a value left the divergence bound';
        const message = `diverged at step ${e.step} (${why}): ${engine.solver} at dt ${engine.dt} is unstable for this model. Click to restart.`;
        this.setState('diverged', message);
        this.dispatchEvent(new CustomEvent('nca-diverged', { detail: { step: e.step, reason: e.reason } }));
      });
      const canvas = document.createElement('canvas');
      canvas.width = config.size;
      canvas.height = config.size;
      canvas.part.add('canvas');
      canvas.setAttribute('role', 'img');
      canvas.setAttribute('aria-label', `Noise-NCA texture ${loaded.model.name} (${engine.solver})`);
      this.canvas = canvas;
      this.root.append(canvas);
      this.draw();
      this.setState(config.paused ? 'paused' : 'running', '');
      this.dataset['backend'] = engine.backend;
      this.dispatchEvent(new CustomEvent('nca-ready', { detail: { backend: engine.backend, reason: choice.reason } }));
      this.kick();
    } catch (e) {
      if (gen !== this.generation) return;
      this.fail(e instanceof Error ? e.message : String(e));
    }
  }

  /** Re-seeds after a divergence and runs on. */
  private restart(): void {
    const e = this.current;
    const c = this.config;
    if (!e || !c || e.destroyed) return;
    const gen = this.generation;
    void e.reset(c.seed).then(() => {
      if (gen !== this.generation) return;
      this.draw();
      this.setState(c.paused ? 'paused' : 'running', '');
      this.kick();
    });
  }

  private draw(): void {
    if (this.current && this.canvas && !this.current.destroyed) this.current.render(this.canvas);
  }

  private wantsToRun(): boolean {
    const c = this.config;
    const e = this.current;
    if (!c || !e || e.destroyed || c.paused || !this.visible || this.state === 'error' || this.state === 'diverged') return false;
    return c.maxSteps === undefined || e.steps < c.maxSteps;
  }

  /** Starts the frame loop when it should run and is not running. */
  private kick(): void {
    if (this.busy || !this.wantsToRun()) return;
    cancelAnimationFrame(this.frame);
    this.frame = requestAnimationFrame(() => void this.tick());
  }

  private async tick(): Promise<void> {
    const e = this.current;
    const c = this.config;
    if (!e || !c || !this.wantsToRun()) return;
    const gen = this.generation;
    this.busy = true;
    try {
      const n = c.maxSteps === undefined ? c.stepsPerFrame : Math.min(c.stepsPerFrame, c.maxSteps - e.steps);
      await e.step(n);
      if (gen !== this.generation) return;
      this.draw();
      if (c.maxSteps !== undefined && e.steps >= c.maxSteps) this.dispatchEvent(new CustomEvent('nca-done', { detail: { steps: e.steps } }));
    } catch (err) {
      if (gen === this.generation) this.fail(err instanceof Error ? err.message : String(err));
      return;
    } finally {
      this.busy = false;
    }
    this.kick();
  }
}

/** Defines <noise-nca> once (a second bundle on the page is a no-op). */
export function defineNoiseNca(tag = 'noise-nca'): void {
  if (!customElements.get(tag)) customElements.define(tag, NoiseNcaElement);
}
