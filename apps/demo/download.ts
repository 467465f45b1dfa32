// Saving a file the page made (a PNG snapshot, a WebM recording): an <a download> on an
// object URL, revoked once the browser has had time to start the download (revoking at
// once can cancel it in some browsers).

export function saveBlob(blob: Blob, name: string): void {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}
