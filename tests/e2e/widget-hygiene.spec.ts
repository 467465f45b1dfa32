import { expect, type Page, test } from '@playwright/test';
import { addWidgets, captureErrors, MODEL_URL, STATIC, WIDGET_PAGE } from './helpers.js';

// The <noise-nca> element as a host page meets it: under a strict Content-Security-Policy,
// written in static HTML with bad attributes, given a model it must not guess about, and a
// model server that never answers.

/** Serves `path` of the static server with this Content-Security-Policy header. */
async function withCsp(page: Page, path: string, policy: string): Promise<string> {
  const url = `${STATIC}${path}`;
  await page.route(url, async (route) => {
    const response = await route.fetch();
    await route.fulfill({ response, headers: { ...response.headers(), 'content-security-policy': policy } });
  });
  return url;
}

/** CSP violations, from the securitypolicyviolation event and from the console. */
async function watchCsp(page: Page): Promise<() => Promise<string[]>> {
  const logged: string[] = [];
  page.on('console', (m) => {
    if (/Content Security Policy|Refused to/i.test(m.text())) logged.push(m.text());
  });
  await page.addInitScript(() => {
    const w = window as unknown as { violations: string[] };
    w.violations = [];
    document.addEventListener('securitypolicyviolation', (e) => w.violations.push(`${e.effectiveDirective} ${e.blockedURI}`));
  });
  return async () => [...(await page.evaluate(() => (window as unknown as { violations: string[] }).violations)), ...logged];
}

interface Rendered {
  state: string;
  steps: number;
  display: string;
  width: string;
  message: string;
}

const rendered = (page: Page, id: string): Promise<Rendered> =>
  page.locator(id).evaluate((el) => {
    const w = el as HTMLElement & { state: string; steps: number };
    const msg = w.shadowRoot?.querySelector('.msg');
    return { state: w.state, steps: w.steps, display: getComputedStyle(w).display, width: getComputedStyle(w).width, message: msg ? getComputedStyle(msg).display : '' };
  });

test("CSP default-src 'self': the widget renders, styled, with no violation", async ({ page }) => {
  const errors = captureErrors(page);
  const violations = await watchCsp(page);
  await page.goto(await withCsp(page, '/tests/e2e/pages/widget-csp.html', "default-src 'self'"));
  await expect(page.locator('#gpu')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await expect.poll(async () => (await rendered(page, '#gpu')).steps, { timeout: 30_000 }).toBeGreaterThan(4);
  // Its stylesheet applies: the host is an inline-block of --nca-size, the message is hidden.
  expect(await rendered(page, '#gpu')).toMatchObject({ display: 'inline-block', width: '32px', message: 'none' });
  expect(await page.locator('#gpu').evaluate((el) => el.shadowRoot?.querySelectorAll('style').length)).toBe(0);
  const pixels = await page.locator('#gpu').screenshot();
  expect(pixels.length).toBeGreaterThan(0);
  expect(await violations()).toEqual([]);
  expect(errors).toEqual([]);
  // The policy is in force (the test would see the widget's violation): an inline <style> is refused.
  await page.evaluate(() => document.head.append(Object.assign(document.createElement('style'), { textContent: 'body { color: red }' })));
  await expect.poll(async () => (await violations()).some((v) => v.startsWith('style-src'))).toBe(true);
});

test("CSP with 'wasm-unsafe-eval': the CPU engine runs under it with no violation", async ({ page }) => {
  const errors = captureErrors(page);
  const violations = await watchCsp(page);
  await page.goto(await withCsp(page, '/tests/e2e/pages/widget-csp-cpu.html', "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'"));
  await expect(page.locator('#cpu')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await expect(page.locator('#cpu')).toHaveAttribute('data-backend', 'cpu');
  await expect.poll(async () => (await rendered(page, '#cpu')).steps, { timeout: 30_000 }).toBeGreaterThan(4);
  expect(await rendered(page, '#cpu')).toMatchObject({ display: 'inline-block', width: '32px', message: 'none' });
  expect(await violations()).toEqual([]);
  expect(errors).toEqual([]);
});

test("CSP default-src 'self' without 'wasm-unsafe-eval': the CPU engine cannot start and the widget says so as a typed nca-error", async ({ page }) => {
  const violations = await watchCsp(page);
  await page.addInitScript(() => {
    document.addEventListener(
      'nca-error',
      (e) => {
        const error = (e as CustomEvent<{ error?: { name?: string } }>).detail.error;
        document.documentElement.setAttribute('data-nca-error', error?.name ?? 'untyped');
      },
      true,
    );
  });
  await page.goto(await withCsp(page, '/tests/e2e/pages/widget-csp-cpu.html', "default-src 'self'"));
  await expect(page.locator('#cpu')).toHaveAttribute('state', 'error', { timeout: 60_000 });
  await expect(page.locator('html')).toHaveAttribute('data-nca-error', 'EngineStartError');
  await expect(page.locator('#cpu').locator('.msg')).toContainText(
    "the CPU engine could not start: the page refused to compile WebAssembly (a Content-Security-Policy needs 'wasm-unsafe-eval'",
  );
  // Only the policy's own refusal of WebAssembly, no style violation.
  const v = await violations();
  expect(v.length).toBeGreaterThan(0);
  expect(v.filter((x) => /style/i.test(x))).toEqual([]);
});

test("CSP without 'wasm-unsafe-eval', backend auto on a software adapter: the CPU engine cannot start, so the WebGPU engine runs and says why", async ({ page }) => {
  const errors = captureErrors(page);
  await page.goto(await withCsp(page, '/tests/e2e/pages/widget-csp-auto.html', "default-src 'self'"));
  await expect(page.locator('#auto')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await expect(page.locator('#auto')).toHaveAttribute('data-backend', 'webgpu');
  await expect.poll(async () => (await rendered(page, '#auto')).steps, { timeout: 30_000 }).toBeGreaterThan(4);
  const reason = await page.locator('#auto').evaluate((el) => (el as HTMLElement & { backendReason: string }).backendReason);
  expect(reason).toMatch(/^WebGPU engine on .+: the CPU engine could not start: the page refused to compile WebAssembly/);
  // The browser's and onnxruntime's own lines about the refused WebAssembly, nothing of the widget's.
  expect(errors.filter((e) => !/CompileError|Content Security Policy|falling back to ArrayBuffer instantiation/.test(e))).toEqual([]);
  expect(errors.some((e) => e.startsWith('<noise-nca>'))).toBe(false);
});

test("CSP with 'wasm-unsafe-eval', backend auto on a software adapter: the CPU engine, as without a policy", async ({ page }) => {
  await page.goto(await withCsp(page, '/tests/e2e/pages/widget-csp-auto.html', "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'"));
  await expect(page.locator('#auto')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await expect(page.locator('#auto')).toHaveAttribute('data-backend', 'cpu');
});

test('a model server that stalls after the request: the widget gives up at its fetch-timeout with a typed error naming the URL', async ({ page }) => {
  // The request is taken and never answered (what a stalled server or proxy does).
  await page.route('**/stalled/model.json', () => undefined);
  await page.addInitScript(() => {
    document.addEventListener(
      'nca-error',
      (e) => document.documentElement.setAttribute('data-nca-error', (e as CustomEvent<{ error?: { name?: string } }>).detail.error?.name ?? 'untyped'),
      true,
    );
  });
  await addWidgets(page, [{ src: '/stalled/model.json', size: '16', 'fetch-timeout': '1' }]);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'loading');
  await expect(page.locator('#w0')).toHaveAttribute('state', 'error', { timeout: 10_000 });
  await expect(page.locator('#w0').locator('.msg')).toContainText('/stalled/model.json: not received within 1 s (the request was aborted)');
  await expect(page.locator('html')).toHaveAttribute('data-nca-error', 'FetchTimeoutError');
});

interface NcaErrorSeen {
  id: string;
  attribute: string | undefined;
  message: string;
}

/** Every nca-error of the page, from before the elements are upgraded. */
async function recordNcaErrors(page: Page): Promise<() => Promise<NcaErrorSeen[]>> {
  await page.addInitScript(() => {
    const w = window as unknown as { ncaErrors: unknown[] };
    w.ncaErrors = [];
    document.addEventListener(
      'nca-error',
      (e) => {
        const d = (e as CustomEvent<{ attribute?: string; message: string }>).detail;
        w.ncaErrors.push({ id: (e.target as HTMLElement).id, attribute: d.attribute, message: d.message });
      },
      true,
    );
  });
  return () => page.evaluate(() => (window as unknown as { ncaErrors: NcaErrorSeen[] }).ncaErrors);
}

test('static HTML: six bad attributes are six error events and six console errors, once each; good ones load once', async ({ page }) => {
  const errors = captureErrors(page);
  const ncaErrors = await recordNcaErrors(page);
  const fetched: string[] = [];
  page.on('request', (r) => {
    if (r.url().endsWith('/model.json')) fetched.push(new URL(r.url()).pathname);
  });
  await page.goto(`${STATIC}/tests/e2e/pages/widget-static.html`);
  await expect(page.locator('#bad')).toHaveAttribute('state', 'error', { timeout: 30_000 });
  await expect(page.locator('#good')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await expect.poll(async () => (await rendered(page, '#good')).steps, { timeout: 30_000 }).toBe(4);
  const seen = await ncaErrors();
  expect(seen.map((e) => e.id)).toEqual(Array(6).fill('bad'));
  expect(seen.map((e) => e.attribute)).toEqual(['solver', 'dt', 'seed', 'size', 'steps-per-frame', 'backend']);
  for (const e of seen) expect(e.message).toContain(`${e.attribute}="`);
  expect(errors.filter((e) => e.startsWith('<noise-nca>:'))).toHaveLength(6);
  expect(errors).toHaveLength(6);
  // The element shows all six.
  const shown = (await page.locator('#bad').evaluate((el) => (el as HTMLElement & { error?: string }).error)) ?? '';
  for (const a of ['solver="rk5"', 'dt="fast"', 'seed="-1"', 'size="4096"', 'backend="metal"', 'steps-per-frame="0"']) expect(shown).toContain(a);
  // One build per element: the good element's model.json was fetched once (not once per attribute).
  expect(fetched.filter((p) => p.includes('dotted_0201-rk4'))).toHaveLength(1);
  expect(fetched.filter((p) => p.includes('bubbly_0101-rk4'))).toHaveLength(0);
  // Fixing one attribute reports nothing new; a new bad value is one new event.
  await page.locator('#bad').evaluate((el) => el.setAttribute('solver', 'heun'));
  await page.locator('#bad').evaluate((el) => el.setAttribute('dt', 'slow'));
  await expect.poll(async () => (await ncaErrors()).length).toBe(7);
  expect((await ncaErrors())[6]).toMatchObject({ attribute: 'dt', message: 'dt="slow" must be a number in [0.001, 2]' });
  await page.waitForTimeout(300);
  expect(await ncaErrors()).toHaveLength(7);
  // All fixed: it runs.
  await page.locator('#bad').evaluate((el) => {
    for (const [k, v] of Object.entries({ dt: '0.5', seed: '1', size: '32', backend: 'cpu', 'steps-per-frame': '1' })) el.setAttribute(k, v);
  });
  await expect(page.locator('#bad')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  expect(await ncaErrors()).toHaveLength(7);
});

test('a model whose training solver is unknown is a load error, as an nca-error event, never Euler', async ({ page }) => {
  const ncaErrors = await recordNcaErrors(page);
  await page.addInitScript(() => {
    document.addEventListener(
      'nca-error',
      (e) => {
        const err = (e as CustomEvent<{ error?: unknown }>).detail.error;
        (e.target as HTMLElement).dataset['errorName'] = err instanceof Error ? err.name : 'none';
      },
      true,
    );
  });
  const url = `${MODEL_URL}?unknown-solver`;
  await page.route(`**${url}`, async (route) => {
    const response = await route.fetch();
    const model = (await response.json()) as { training: Record<string, unknown> };
    model.training['solver'] = 'rk5';
    await route.fulfill({ response, json: model });
  });
  await page.goto(WIDGET_PAGE);
  await page.waitForFunction(() => customElements.get('noise-nca') !== undefined);
  await page.evaluate((src) => {
    for (const [id, solver] of [
      ['trained', null],
      ['asked', 'heun'],
    ] as const) {
      const el = document.createElement('noise-nca');
      el.id = id;
      el.setAttribute('src', src);
      el.setAttribute('size', '32');
      el.setAttribute('backend', 'cpu');
      if (solver) el.setAttribute('solver', solver);
      document.body.append(el);
    }
  }, url);
  for (const id of ['#trained', '#asked']) {
    await expect(page.locator(id)).toHaveAttribute('state', 'error', { timeout: 30_000 });
    await expect(page.locator(id)).toHaveAttribute('data-error-name', /^Model\w*Error$/);
    expect(await page.locator(id).evaluate((el) => (el as HTMLElement & { engine?: unknown }).engine)).toBeUndefined();
  }
  const seen = await ncaErrors();
  expect(seen.map((e) => e.id).sort()).toEqual(['asked', 'trained']);
  for (const e of seen) {
    expect(e.attribute).toBeUndefined();
    expect(e.message).toMatch(/training\.solver/);
    expect(e.message).toContain('rk5');
  }
});
