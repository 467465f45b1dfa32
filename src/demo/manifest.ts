import { isSolverName, type SolverName } from '../tableaux.js';

// public/models/manifest.json (docs/model-format.md): the models the demo offers.

export interface ManifestEntry {
  readonly id: string;
  readonly name: string;
  /** Absolute URL of model.json. */
  readonly url: string;
  /** Absolute URL of the target thumbnail, when listed. */
  readonly thumbnail: string | undefined;
  readonly texture: string;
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
  const root = json as { version?: unknown; models?: unknown };
  if (typeof json !== 'object' || json === null || root.version !== 1 || !Array.isArray(root.models)) {
    throw new ManifestError(`the model manifest ${base.pathname} is not a version-1 manifest ({"version": 1, "models": [...]})`);
  }
  const out: ManifestEntry[] = [];
  for (const [i, raw] of (root.models as unknown[]).entries()) {
    const m = raw as Record<string, unknown>;
    const id = str(m['id']);
    const path = str(m['path']);
    if (!id || !path) throw new ManifestError(`manifest ${base.pathname}: models[${i}] needs string "id" and "path"`);
    const thumb = str(m['thumbnail']);
    const solver = m['solver'];
    out.push({
      id,
      name: str(m['name']) ?? id,
      url: new URL(path, base).href,
      thumbnail: thumb ? new URL(thumb, base).href : undefined,
      texture: str(m['texture']) ?? '',
      solver: isSolverName(solver) ? solver : undefined,
      dt: finite(m['dt']),
      iterations: finite(m['iterations']),
      finalLoss: finite(m['final_loss']),
    });
  }
  return out;
}
