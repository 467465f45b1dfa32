import { expect, test } from '@playwright/test';
import fc from 'fast-check';
import { inputString } from '../ts/helpers/input-strings.js';
import { MODEL_URL, WIDGET_PAGE } from './helpers.js';

// The widget's attributes, property-tested on the real element (tests/ts/input-properties.test.ts
// tests their parse alone): any string for any attribute, on an element that loads a real model
// and starts a real engine. Each case must settle (running, paused, diverged, or error with its
// message shown) within 30 s, and nothing may reach the host page: no uncaught exception, no
// unhandled rejection. Bounded: 100 cases, fast-check's seed printed on a failure to replay it.

const SETTLED = ['running', 'paused', 'diverged', 'error'];

test('any string for any widget attribute: the element settles, with a message if it refuses, and nothing escapes', async ({ page }) => {
  test.setTimeout(600_000);
  const escaped: string[] = [];
  page.on('pageerror', (e) => escaped.push(e.message));
  await page.goto(WIDGET_PAGE);
  await page.waitForFunction(() => customElements.get('noise-nca') !== undefined);
  // The element's own attribute list; mostly the fixture model with random others, sometimes a random src too.
  const names = await page.evaluate(() => [...((customElements.get('noise-nca') as unknown as { observedAttributes: string[] }).observedAttributes ?? [])]);
  expect(names).toContain('fetch-timeout');
  const seen: Record<string, number> = {};
  const attributes = fc.dictionary(fc.constantFrom(...names), inputString, { maxKeys: 5 });
  await fc.assert(
    fc.asyncProperty(attributes, async (attrs) => {
      const result = await page.evaluate(
        async ([a, settled]) => {
          const el = document.createElement('noise-nca') as HTMLElement & { state: string; error?: string };
          for (const [k, v] of Object.entries(a)) el.setAttribute(k, v);
          document.body.append(el);
          const t0 = performance.now();
          while (!settled.includes(el.state) && performance.now() - t0 < 30_000) await new Promise((r) => setTimeout(r, 50));
          const out = { state: el.state, error: el.error ?? '' };
          el.remove();
          return out;
        },
        [{ src: MODEL_URL, size: '16', ...attrs }, SETTLED] as const,
      );
      expect(SETTLED, JSON.stringify({ attrs, result })).toContain(result.state);
      seen[result.state] = (seen[result.state] ?? 0) + 1;
      if (result.state === 'error') expect(result.error.trim().length, JSON.stringify({ attrs, result })).toBeGreaterThan(0);
    }),
    { numRuns: 100 },
  );
  console.log(`widget attribute cases by the state they settled in: ${JSON.stringify(seen)}`);
  // Both ways were taken: elements that ran and elements that refused.
  expect(seen['error']).toBeGreaterThan(0);
  expect((seen['running'] ?? 0) + (seen['paused'] ?? 0)).toBeGreaterThan(0);
  expect(escaped).toEqual([]);
});
