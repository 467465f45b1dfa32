import AxeBuilder from '@axe-core/playwright';
import { expect, type Page, test } from '@playwright/test';

// The demo's layout from a phone to a wide screen: nothing clipped or spilling out of its box
// or the window, the texture on the first screen, and an accessibility scan (axe) with no
// serious or critical violation. On the bundled manifest (its real names and 13 cards), in
// comparison mode with a link the page corrects (the longest captions and notice it shows).

const WIDTHS = [320, 390, 768, 1024, 1280, 1920] as const;
const VIEW = '/index.html?backend=cpu&paused=1&compare=1&solver2=euler&model=nope&seed=x';

async function open(page: Page, width: number): Promise<void> {
  await page.setViewportSize({ width, height: width < 800 ? 844 : 900 });
  await page.goto(VIEW);
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
}

/** Elements whose content is cut off by their own box, or that reach past the window's right edge; scrolling boxes are not faults. */
function overflows(page: Page): Promise<string[]> {
  return page.evaluate(() => {
    const name = (el: Element): string => `${el.tagName.toLowerCase()}${el.id ? `#${el.id}` : ''}${el.classList.length ? `.${[...el.classList].join('.')}` : ''}`;
    const faults: string[] = [];
    const width = document.documentElement.clientWidth;
    if (document.documentElement.scrollWidth > width) faults.push(`the page scrolls sideways: ${document.documentElement.scrollWidth} px in a ${width} px window`);
    for (const el of document.body.querySelectorAll<HTMLElement>('*')) {
      const style = getComputedStyle(el);
      if (style.display === 'none' || style.visibility === 'hidden' || el.closest('[hidden]')) continue;
      const r = el.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) continue;
      // Inside a box that scrolls sideways on purpose (the phone's picker gallery), a card past the edge is reachable.
      let inScroller = false;
      for (let p = el.parentElement; p; p = p.parentElement) if (/auto|scroll/.test(getComputedStyle(p).overflowX)) inScroller = true;
      if (!inScroller && r.right > width + 0.5) faults.push(`${name(el)} reaches ${Math.round(r.right)} px, past the window's ${width} px`);
      const clips = /hidden|clip/.test(style.overflowX) || /hidden|clip/.test(style.overflowY);
      if (clips && (el.scrollWidth > el.clientWidth + 1 || el.scrollHeight > el.clientHeight + 1))
        faults.push(`${name(el)} clips its content (${el.scrollWidth}x${el.scrollHeight} in ${el.clientWidth}x${el.clientHeight})`);
    }
    return faults;
  });
}

for (const width of WIDTHS) {
  test(`at ${width} px wide nothing is clipped or spills out, and the texture is on the first screen`, async ({ page }) => {
    await open(page, width);
    expect(await overflows(page)).toEqual([]);
    await expect(page.locator('#box-a canvas')).toBeInViewport();
  });
}

test('the overflow check finds a clipped box and an element past the window', async ({ page }) => {
  await open(page, 390);
  await page.evaluate(() => {
    const clipped = Object.assign(document.createElement('p'), { id: 'planted-clip', textContent: 'a sentence far too long for its box' });
    clipped.style.cssText = 'width: 60px; overflow: hidden; white-space: nowrap';
    const wide = Object.assign(document.createElement('div'), { id: 'planted-wide' });
    wide.style.cssText = 'width: 600px; height: 4px';
    document.querySelector('#stage')?.append(clipped, wide);
  });
  const faults = await overflows(page);
  expect(faults).toContainEqual(expect.stringMatching(/^p#planted-clip clips its content/));
  expect(faults).toContainEqual(expect.stringMatching(/^div#planted-wide reaches \d+ px, past the window's 390 px$/));
});

for (const width of [390, 1280] as const) {
  test(`accessibility at ${width} px: no serious or critical axe violation`, async ({ page }) => {
    await open(page, width);
    const result = await new AxeBuilder({ page }).analyze();
    const serious = result.violations.filter((v) => v.impact === 'serious' || v.impact === 'critical');
    expect(serious.map((v) => `${v.id}: ${v.help} (${v.nodes.map((n) => n.target.join(' ')).join(', ')})`)).toEqual([]);
  });
}
