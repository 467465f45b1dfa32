import { isSolverName, type SolverName } from '../../src/tableaux.js';

// public/models/manifest.json (docs/model-format.md): the models the demo offers. Older
// manifests without "group", "image_size" or "noise_level" still load: the group is then
// derived from what the entry does have.

export interface ManifestEntry {
  readonly id: string;
  readonly name: string;
  /** Absolute URL of model.json. */
  readonly url: string;
  /** Absolute URL of the target thumbnail, when listed. */
  readonly thumbnail: string | undefined;
  /** The target image's file name, e.g. "bubbly_0101.jpg" ('' when unknown). */
  readonly texture: string;
  /** The picker's card: models of one texture, size and noise level (e.g. "bubbly_0101 · 64 px · noise 0.15"). */
  readonly group: string;
  /** Training image (and state) side in px. */
  readonly imageSize: number | undefined;
  readonly noiseLevel: number | undefined;
  readonly solver: SolverName | undefined;
  readonly dt: number | undefined;
  readonly iterations: number | undefined;
  readonly finalLoss: number | undefined;
}

export class ManifestError extends Error {
  override name = 'ManifestError';
}

function str(v: unknown): string | undefined {
  return typeof v === 'string' && v.length > 0 ? v : undefined;
}

function finite(v: unknown): number | undefined {
  return typeof v === 'number' && Number.isFinite(v) ? v : undefined;
}

/** "bubbly_0101.jpg" -> "bubbly_0101". */
export function textureStem(texture: string): string {
  const base = texture.slice(texture.lastIndexOf('/') + 1);
  const dot = base.lastIndexOf('.');
  return dot > 0 ? base.slice(0, dot) : base;
}

/** The group of manifest.py's group_key, for entries that do not list one. */
export function deriveGroup(texture: string, imageSize: number | undefined, noiseLevel: number | undefined, fallback: string): string {
  const parts = [texture ? textureStem(texture) : fallback];
  if (imageSize !== undefined) parts.push(`${imageSize} px`);
  if (noiseLevel !== undefined) parts.push(`noise ${noiseLevel}`);
  return parts.join(' · ');
}

/** Validates a parsed manifest; paths resolve against the manifest's URL. */
export function parseManifest(json: unknown, base: URL): ManifestEntry[] {
  const root = json as { version?: unknown; models?: unknown };
  if (typeof json !== 'object' || json === null || root.version !== 1 || !Array.isArray(root.models)) {
    throw new ManifestError(`the model manifest ${base.pathname} is not a version-1 manifest ({"version": 1, "models": [...]})`);
  }
  const out: ManifestEntry[] = [];
  for (const [i, raw] of (root.models as unknown[]).entries()) {
    const m = (typeof raw === 'object' && raw !== null ? raw : {}) as Record<string, unknown>;
    const id = str(m['id']);
    const path = str(m['path']);
    if (!id || !path) throw new ManifestError(`manifest ${base.pathname}: models[${i}] needs string "id" and "path"`);
    const thumb = str(m['thumbnail']);
    const solver = m['solver'];
    const texture = str(m['texture']) ?? '';
    const imageSize = finite(m['image_size']);
    const noiseLevel = finite(m['noise_level']);
    out.push({
      id,
      name: str(m['name']) ?? id,
      url: new URL(path, base).href,
      thumbnail: thumb ? new URL(thumb, base).href : undefined,
      texture,
      group: str(m['group']) ?? deriveGroup(texture, imageSize, noiseLevel, id),
      imageSize,
      noiseLevel,
      solver: isSolverName(solver) ? solver : undefined,
      dt: finite(m['dt']),
      iterations: finite(m['iterations']),
      finalLoss: finite(m['final_loss']),
    });
  }
  return out;
}

export async function loadManifest(url: string): Promise<ManifestEntry[]> {
  const base = new URL(url, location.href);
  let response: Response;
  try {
    response = await fetch(base.href);
  } catch (e) {
    throw new ManifestError(`the model manifest ${base.pathname} could not be fetched (${e instanceof Error ? e.message : String(e)})`);
  }
  if (!response.ok) throw new ManifestError(`the model manifest ${base.pathname} is missing (HTTP ${response.status})`);
  let json: unknown;
  try {
    json = JSON.parse(await response.text());
  } catch {
    // A dev server answers unknown paths with index.html.
    throw new ManifestError(`the model manifest ${base.pathname} is missing or is not JSON`);
  }
  return parseManifest(json, base);
}
