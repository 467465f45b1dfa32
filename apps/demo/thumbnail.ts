import { fetchCapped, MODEL_LIMITS } from '../../src/index.js';

// The picker's thumbnails come through the capped fetch (src/load/fetch-capped.ts), not a plain
// <img src>, which reads a file of any size. Each is fetched when its card first nears the
// viewport, as loading="lazy" would. Only PNG and JPEG bytes are shown, as a blob of that
// type: a blob URL has the page's origin, so an SVG (which can script when opened) never
// becomes one.

const SIGNATURES: readonly { readonly type: string; readonly magic: readonly number[] }[] = [
  { type: 'image/png', magic: [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a] },
  { type: 'image/jpeg', magic: [0xff, 0xd8, 0xff] },
];

/** The image type of `bytes` by their signature, or undefined for anything else. */
export function thumbnailType(bytes: Uint8Array): string | undefined {
  return SIGNATURES.find((s) => s.magic.every((b, i) => bytes[i] === b))?.type;
}

async function load(img: HTMLImageElement, url: string): Promise<void> {
  const bytes = await fetchCapped(url, MODEL_LIMITS.maxThumbnailBytes);
  const type = thumbnailType(bytes);
  if (!type) throw new Error(`${url} is not a PNG or JPEG image`);
  const src = URL.createObjectURL(new Blob([bytes.slice()], { type }));
  const release = (): void => URL.revokeObjectURL(src);
  img.addEventListener('load', release, { once: true });
  img.addEventListener('error', release, { once: true });
  img.src = src;
}

/**
 * Shows the thumbnail at `url` in `img`. The image is decoration (the card's text names the
 * model), so a failed or refused one leaves it blank, with the reason in data-thumbnail-error.
 */
export function showThumbnail(img: HTMLImageElement, url: string): void {
  const start = (): void => {
    load(img, url).catch((e: unknown) => {
      img.dataset['thumbnailError'] = e instanceof Error ? e.message : String(e);
    });
  };
  if (typeof IntersectionObserver === 'undefined') {
    start();
    return;
  }
  const observer = new IntersectionObserver(
    (entries) => {
      if (!entries.some((e) => e.isIntersecting)) return;
      observer.disconnect();
      start();
    },
    { rootMargin: '200px' },
  );
  observer.observe(img);
}
