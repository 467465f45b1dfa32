import { FileReferenceError } from '../errors.js';

// The one check of a file reference (files.onnx, files.thumbnail, a manifest's path and
// thumbnail): a file inside the referring file's folder, on its origin. URL parsing is
// lenient (a backslash is a slash, tabs and newlines vanish, leading spaces are trimmed,
// `%2e%2e` is `..`, `//host` is another origin), so the reference is held to a strict grammar
// as written, before any parser sees it, and the resolved URL is checked again.

/** The longest reference accepted (the loader's string cap, json-read.ts). */
export const MAX_FILE_REF_CHARS = 1024;

/** One path segment: URL-unreserved characters only (no '%', '\', ':', '?', '#', space, control or non-ASCII). */
const SEGMENT = /^[A-Za-z0-9._~-]+$/;

/** Throws FileReferenceError naming `field` unless `ref` is '/'-separated segments, none '.' or '..'. */
export function checkFileRef(ref: string, field: string): string {
  const ok = ref.length > 0 && ref.length <= MAX_FILE_REF_CHARS && ref.split('/').every((s) => SEGMENT.test(s) && s !== '.' && s !== '..');
  if (!ok) {
    throw new FileReferenceError(
      field,
      `must be a relative path of '/'-separated names of letters, digits and . _ ~ - (no '.' or '..' segment), got ${JSON.stringify(ref.slice(0, 200))}`,
    );
  }
  return ref;
}

/** The URL of `ref` relative to `base` (the referring file's URL), checked to lie in base's folder on base's origin. */
export function resolveFileRef(ref: string, base: string | URL, field: string): URL {
  checkFileRef(ref, field);
  let from: URL;
  let url: URL;
  try {
    from = new URL(base);
    url = new URL(ref, from);
  } catch {
    // data: and blob: URLs cannot be bases: there is no folder to be inside.
    throw new FileReferenceError(field, `cannot be resolved against ${String(base).slice(0, 200)}`);
  }
  const folder = new URL('.', from);
  if (url.protocol !== from.protocol || url.origin !== from.origin || !url.pathname.startsWith(folder.pathname) || url.search !== '' || url.hash !== '') {
    throw new FileReferenceError(field, `${JSON.stringify(ref)} resolves to ${url.href}, outside ${folder.href}`);
  }
  return url;
}
