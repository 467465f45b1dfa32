import { expect, type Page } from '@playwright/test';

// Shared pieces of the e2e specs: the test-only manifest (small 64 px models copied from a
// quick study run, so baselines never change when the bundled models land), console
// error capture and a "is this still noise?" measure.

/** The plain static server of the widget pages (no dev-server transforms, as a host page would be served). */
export const STATIC = `http://127.0.0.1:${process.env['E2E_STATIC_PORT'] ?? 4174}`;
export const WIDGET_PAGE = `${STATIC}/tests/e2e/pages/widget.html`;

export const MANIFEST = '/tests/e2e/fixtures/manifest.json';
/**
 * The picker's grouping: 2 textures x 3 training solvers in the zoo's manifest format
 * (group, image_size, noise_level), listed out of tableau order. It reuses the three test
 * models: the Heun entries point at Euler weights, and every dotted_0201 entry at the RK4 ones.
 */
export const ZOO_MANIFEST = '/tests/e2e/fixtures/zoo-manifest.json';
export const MODEL = 'bubbly_0101-rk4';
export const MODEL_URL = '/tests/e2e/fixtures/models/bubbly_0101-rk4/model.json';

export function demoUrl(params: Record<string, string | number>): string {
  const p = new URLSearchParams({ manifest: MANIFEST, ...Object.fromEntries(Object.entries(params).map(([k, v]) => [k, String(v)])) });
  return `/index.html?${p.toString()}`;
}

/** Collects console errors and uncaught page errors. */
export function captureErrors(page: Page): string[] {
  const errors: string[] = [];
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  page.on('pageerror', (e) => errors.push(e.message));
  return errors;
}

export async function openDemo(page: Page, params: Record<string, string | number>): Promise<void> {
  await page.goto(demoUrl(params));
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
}

/** Waits until the demo paused itself at its `stop` step. */
export async function waitStopped(page: Page, steps: number): Promise<void> {
  await expect(page.locator('body')).toHaveAttribute('data-steps', String(steps), { timeout: 60_000 });
  await expect(page.locator('body')).toHaveAttribute('data-playing', '0');
  await page.evaluate(() => (window as unknown as { ncaDemo: { idle(): Promise<void> } }).ncaDemo.idle());
}

export interface Pixels {
  width: number;
  height: number;
  data: number[];
}

export function demoPixels(page: Page): Promise<Pixels> {
  return page.evaluate(() => (window as unknown as { ncaDemo: { pixels(): Promise<Pixels> } }).ncaDemo.pixels());
}

/** Luminance of a region (x0..x0+w) of an RGBA image. */
function luminance(p: Pixels, x0: number, w: number): number[] {
  const out: number[] = [];
  for (let y = 0; y < p.height; y++) {
    for (let x = x0; x < x0 + w; x++) {
      const i = (y * p.width + x) * 4;
      out.push(0.299 * (p.data[i] ?? 0) + 0.587 * (p.data[i + 1] ?? 0) + 0.114 * (p.data[i + 2] ?? 0));
    }
  }
  return out;
}

/** Lag-1 sums of one W x H plane (x and y neighbours, torus), around the plane's mean. */
function lag1Sums(plane: ArrayLike<number>, w: number, h: number): { c: number; v: number } {
  let mean = 0;
  for (let i = 0; i < w * h; i++) mean += plane[i] ?? 0;
  mean /= w * h;
  let v = 0;
  let c = 0;
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const a = (plane[y * w + x] ?? 0) - mean;
      const r = (plane[y * w + ((x + 1) % w)] ?? 0) - mean;
      const d = (plane[((y + 1) % h) * w + x] ?? 0) - mean;
      v += a * a;
      c += 0.5 * (a * r + a * d);
    }
  }
  return { c, v };
}

/**
 * Mean lag-1 spatial autocorrelation of luminance (x and y neighbours, torus): about 0
 * for the seed's per-cell noise, clearly positive once a texture with structure grew.
 */
export function autocorrelation(p: Pixels, x0 = 0, w = p.width): number {
  const { c, v } = lag1Sums(luminance(p, x0, w), w, p.height);
  return v === 0 ? 0 : c / v;
}

/** The same measure on an engine's C x H x W state, pooled over its RGB channels (0-2). */
export function stateAutocorrelation(state: readonly number[], w: number, h: number): number {
  let c = 0;
  let v = 0;
  for (let ch = 0; ch < 3; ch++) {
    const sums = lag1Sums(state.slice(ch * w * h, (ch + 1) * w * h), w, h);
    c += sums.c;
    v += sums.v;
  }
  return v === 0 ? 0 : c / v;
}

/** Mean absolute difference of two equally sized RGBA images (0..255). */
export function meanAbsDiff(a: Pixels, b: Pixels): number {
  let s = 0;
  for (let i = 0; i < a.data.length; i++) s += Math.abs((a.data[i] ?? 0) - (b.data[i] ?? 0));
  return s / a.data.length;
}

export interface DemoHook {
  state(): Record<string, unknown>;
  steps(): number[];
  backend(): string | undefined;
  diverged(): boolean[];
  idle(): Promise<void>;
  erase(x: number, y: number): Promise<void>;
  run(n: number): Promise<void>;
  readState(i?: number): Promise<number[]>;
}

/** Sets a range input's value and fires 'input', as a drag would. */
export async function setRange(page: Page, selector: string, value: number): Promise<void> {
  await page.locator(selector).evaluate((el, v) => {
    (el as HTMLInputElement).value = String(v);
    el.dispatchEvent(new Event('input', { bubbles: true }));
  }, value);
}

/** Runs fn(window.ncaDemo, arg) in the page; fn must use only its parameters. */
export function hook<T, A = null>(page: Page, fn: (h: DemoHook, arg: A) => T | Promise<T>, arg?: A): Promise<T> {
  return page.evaluate(`(async () => { const h = window.ncaDemo; return (${fn.toString()})(h, ${JSON.stringify(arg ?? null)}); })()`) as Promise<T>;
}

/** The widget events addWidgets can log, into each element's `events` ('nca-ready recovered' after a recovery). */
export const WIDGET_EVENTS = ['nca-ready', 'nca-error', 'nca-devicelost', 'nca-diverged'] as const;

/** Adds <noise-nca> elements w0, w1, ... with these attributes to the widget test page; logEvents: record WIDGET_EVENTS on each. */
export async function addWidgets(page: Page, attrs: Record<string, string>[], logEvents = false): Promise<void> {
  await page.goto(WIDGET_PAGE);
  await page.waitForFunction(() => customElements.get('noise-nca') !== undefined);
  await page.evaluate(
    ([list, types]) => {
      for (const [i, a] of list.entries()) {
        const el = document.createElement('noise-nca');
        el.id = `w${i}`;
        const events: string[] = [];
        (el as unknown as { events: string[] }).events = events;
        for (const type of types) el.addEventListener(type, (e) => events.push(`${type}${(e as CustomEvent<{ recovered?: boolean }>).detail.recovered ? ' recovered' : ''}`));
        for (const [k, v] of Object.entries(a)) el.setAttribute(k, v);
        document.body.append(el);
      }
    },
    [attrs, logEvents ? [...WIDGET_EVENTS] : []] as const,
  );
}
