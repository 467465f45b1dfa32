import type { Fetch } from '../../src/index.js';

// The files of a model the user gives the demo (dropped on the page or picked with a file
// dialog), served to loadModel (src/load/load.ts) by a fetch function over them under a made-up
// https base URL. loadModel then applies every check of a bundled model unchanged: the byte
// caps, the file-reference grammar (a data: or blob: URL could not be a base: it has no
// folder), field.onnx's digest and its graph. The .invalid domain never resolves, and the
// fetch function answers only from the given files, so nothing is requested from anywhere.

/** The made-up origin of given files: https, so file references resolve as on a server. */
export const LOCAL_FILES_ORIGIN = 'https://local-files.invalid';

/** At most this many files are read from one drop or dialog (an nca-export folder holds three). */
export const MAX_GIVEN_FILES = 64;
/** Folders deeper than this below a dropped folder are not read. */
const MAX_DEPTH = 3;

/** One given file and its '/'-separated path inside what was given ("bubbly/model.json", or "model.json"). */
export interface GivenFile {
  readonly path: string;
  readonly file: File;
}

/** The files of one model folder, by their path relative to its model.json. */
export interface GivenModel {
  /** Where model.json was among the given files ("bubbly/model.json"), for messages. */
  readonly label: string;
  readonly files: ReadonlyMap<string, File>;
}

/** Nothing usable was given (no model.json, too many files, an unreadable folder). */
export class UserModelError extends Error {
  override name = 'UserModelError';
}

/** One model per model.json among `given`, with the files of its folder and below. */
export function givenModels(given: readonly GivenFile[]): GivenModel[] {
  const out: GivenModel[] = [];
  for (const g of given) {
    if (g.path !== 'model.json' && !g.path.endsWith('/model.json')) continue;
    const folder = g.path.slice(0, g.path.length - 'model.json'.length);
    const files = new Map<string, File>();
    for (const h of given) if (h.path.startsWith(folder)) files.set(h.path.slice(folder.length), h.file);
    out.push({ label: g.path, files });
  }
  if (out.length === 0) {
    const names = given
      .slice(0, 5)
      .map((g) => g.path)
      .join(', ');
    throw new UserModelError(`no model.json among the ${given.length} file(s) given (${names}): give the folder nca-export wrote, or its model.json and field.onnx`);
  }
  return out;
}

/** A fetch over `files` for URLs inside `folder` (a URL ending in '/'): the file's bytes, with its size as Content-Length so the caps apply before it is read. */
export function givenFilesFetch(folder: string, files: ReadonlyMap<string, File>): Fetch {
  return (url) => {
    const file = url.startsWith(folder) ? files.get(url.slice(folder.length)) : undefined;
    if (!file) return Promise.reject(new Error(`${url.startsWith(folder) ? url.slice(folder.length) : url} is not among the files given`));
    return Promise.resolve(new Response(file, { status: 200, headers: { 'content-length': String(file.size) } }));
  };
}

/** The files of an <input type=file> (multiple, or a webkitdirectory one: then with their folder paths). */
export function inputFiles(list: FileList | null): GivenFile[] {
  const files = [...(list ?? [])];
  if (files.length > MAX_GIVEN_FILES) throw new UserModelError(`${files.length} files given; at most ${MAX_GIVEN_FILES} are read`);
  return files.map((file) => ({ path: file.webkitRelativePath || file.name, file }));
}

/**
 * What a drop holds. The entries must be taken during the drop event (the DataTransfer is
 * emptied after it), so this returns at once the reading that follows.
 */
export function droppedFiles(dt: DataTransfer): Promise<GivenFile[]> {
  const entries: FileSystemEntry[] = [];
  const loose: File[] = [];
  for (const item of [...dt.items]) {
    if (item.kind !== 'file') continue;
    const entry = item.webkitGetAsEntry();
    const file = entry ? null : item.getAsFile();
    if (entry) entries.push(entry);
    else if (file) loose.push(file);
  }
  return (async () => {
    const out: GivenFile[] = loose.map((file) => ({ path: file.name, file }));
    for (const e of entries) await readEntry(e, '', 0, out);
    return out;
  })();
}

async function readEntry(entry: FileSystemEntry, prefix: string, depth: number, out: GivenFile[]): Promise<void> {
  if (entry.isFile) {
    if (out.length >= MAX_GIVEN_FILES) throw new UserModelError(`more than ${MAX_GIVEN_FILES} files dropped; drop the model's folder alone`);
    const file = await new Promise<File>((resolve, reject) => (entry as FileSystemFileEntry).file(resolve, reject));
    out.push({ path: prefix + entry.name, file });
    return;
  }
  if (!entry.isDirectory || depth > MAX_DEPTH) return;
  const reader = (entry as FileSystemDirectoryEntry).createReader();
  // readEntries hands a folder over in batches, until an empty one.
  for (;;) {
    const batch = await new Promise<FileSystemEntry[]>((resolve, reject) => reader.readEntries(resolve, reject));
    if (batch.length === 0) return;
    for (const child of batch) await readEntry(child, `${prefix}${entry.name}/`, depth + 1, out);
  }
}
