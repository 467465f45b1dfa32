// Rewrites docs/screenshots/*.png (the README's pictures) from the running demo server:
//   scripts/demo.sh &   then   node scripts/docs-screenshots.mjs [http://127.0.0.1:5173]
// Each view is paused at a fixed step, so a rerun gives the same pictures.
import { chromium } from '@playwright/test';
import { CHROMIUM_PATH, COMMON_FLAGS, SWIFTSHADER_WEBGPU_FLAGS } from './chromium-flags.mjs';

const base = process.argv[2] ?? 'http://127.0.0.1:5173';
const browser = await chromium.launch({ executablePath: CHROMIUM_PATH, args: [...COMMON_FLAGS, ...SWIFTSHADER_WEBGPU_FLAGS] });
const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });

async function demoAt(query, steps, file) {
  await page.goto(`${base}/?${query}&stop=${steps}`);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 60_000 });
  await page.waitForFunction((n) => document.body.dataset.steps === String(n) && document.body.dataset.playing === '0', steps, { timeout: 120_000 });
  await page.screenshot({ path: file });
}

await demoAt('model=banded_0037-rk4&seed=1', 200, 'docs/screenshots/demo.png');
await demoAt('model=honeycombed_0061-rk4&seed=1&compare=1&solver=rk4&solver2=euler', 200, 'docs/screenshots/demo-compare-rk4-vs-euler.png');
// The exact flow next to a fixed-step solver: an RK4-trained model under dopri5 (left) and Euler (right).
await demoAt('model=banded_0037-rk4-64px&seed=1&compare=1&solver=dopri5&solver2=euler', 200, 'docs/screenshots/demo-compare-dopri5-vs-euler.png');
// The perception aligned on the polar field: the banded texture's bands become rings around the centre.
await demoAt('model=banded_0037-heun-128px&seed=1&alignment=polar', 300, 'docs/screenshots/demo-polar.png');
// Blending: the banded texture with the dotted model painted into a disc by the blend brush, at amount 1.
await page.goto(`${base}/?model=banded_0037-rk4-128px&seed=1&zoom=2&blend=dotted_0201-heun-128px&blendamount=1&paused=1&stop=300`);
await page.waitForSelector('body[data-ready="1"]', { timeout: 60_000 });
await page.locator('#blend-paint').check();
await page.locator('#brush-radius').fill('24');
const box = await page.locator('#box-a canvas').boundingBox();
await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
await page.click('#play');
await page.waitForFunction(() => document.body.dataset.steps === '300' && document.body.dataset.playing === '0', null, { timeout: 180_000 });
await page.evaluate(() => window.scrollTo(0, 0)); // checking the brush scrolled the controls into view
await page.screenshot({ path: 'docs/screenshots/demo-blend.png' });
// A phone (390 x 844): the texture on the first screen, the picker a row of cards below it.
const phone = await browser.newPage({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2 });
await phone.goto(`${base}/?model=honeycombed_0061-rk4-128px&seed=1&zoom=2&stop=200`);
await phone.waitForSelector('body[data-ready="1"]', { timeout: 60_000 });
await phone.waitForFunction(() => document.body.dataset.steps === '200' && document.body.dataset.playing === '0', null, { timeout: 120_000 });
await phone.screenshot({ path: 'docs/screenshots/demo-phone.png' });
await phone.close();
// The example page: wait for the Euler widget's diverged state, then pause the other.
await page.goto(`${base}/examples/two-widgets.html`);
await page.waitForFunction(() => document.querySelector('#right')?.getAttribute('state') === 'diverged' && document.querySelector('#left')?.steps >= 150, null, {
  timeout: 180_000,
});
await page.evaluate(() => document.querySelector('#left')?.setAttribute('paused', ''));
await page.screenshot({ path: 'docs/screenshots/two-widgets.png' });
// The site's other pages, at a desktop and a phone size: each once its tiles or widgets have grown, then paused.
const pauseAll = (p) =>
  p.evaluate(() => {
    // A diverged element restarts on any change of its attributes: it is left as it stopped.
    for (const w of document.querySelectorAll('noise-nca')) if (w.getAttribute('state') !== 'diverged') w.setAttribute('paused', '');
  });
async function sitePage(path, ready, file, viewport, show) {
  const p = await browser.newPage({ viewport, deviceScaleFactor: viewport.width < 800 ? 2 : 1 });
  await p.goto(`${base}/${path}`);
  // An element runs only while on screen: bring the one the picture is about into view.
  if (show) await p.locator(show).scrollIntoViewIfNeeded();
  await p.waitForFunction(ready, null, { timeout: 180_000 });
  await pauseAll(p);
  await p.screenshot({ path: file });
  await p.close();
}
const desktop = { width: 1280, height: 900 };
const phoneSize = { width: 390, height: 844 };
// The tiles on the first screen (three side by side on a desktop, one on a phone): the others are paused off screen.
const galleryGrown = () => {
  const w = [...document.querySelectorAll('.tile noise-nca')].filter((x) => x.getBoundingClientRect().top < innerHeight);
  return w.length > 0 && w.every((x) => x.steps >= 150);
};
const studyGrown = () => document.querySelector('#compare-right')?.getAttribute('state') === 'diverged' && document.querySelector('#compare-left')?.steps >= 150;
await sitePage('gallery.html', galleryGrown, 'docs/screenshots/gallery.png', desktop);
await sitePage('gallery.html', galleryGrown, 'docs/screenshots/gallery-phone.png', phoneSize);
await sitePage('study.html', studyGrown, 'docs/screenshots/study.png', desktop);
await sitePage('study.html', studyGrown, 'docs/screenshots/study-phone.png', phoneSize, '#compare-right');
await browser.close();
console.log(
  'wrote docs/screenshots/demo.png, demo-compare-rk4-vs-euler.png, demo-compare-dopri5-vs-euler.png, demo-polar.png, demo-blend.png, demo-phone.png, two-widgets.png, gallery.png, gallery-phone.png, study.png, study-phone.png',
);
