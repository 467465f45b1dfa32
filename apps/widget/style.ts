// The element's shadow-root styles as one constructed stylesheet (adoptedStyleSheets),
// shared by every <noise-nca> of the page. A <style> element inside the shadow root is
// inline style to a Content-Security-Policy and is blocked under `default-src 'self'`;
// a constructed sheet is not, so the element needs no 'unsafe-inline' from its host.

const CSS = `
:host { display: inline-block; position: relative; width: var(--nca-size, 128px); aspect-ratio: 1; background: #111; vertical-align: top; }
canvas { width: 100%; height: 100%; display: block; image-rendering: pixelated; }
.msg { position: absolute; inset: 0; display: flex; align-items: center; justify-content: center; padding: 6px;
  font: 12px/1.3 system-ui, sans-serif; color: #ddd; text-align: center; box-sizing: border-box; overflow: auto; }
:host([state="error"]) .msg { color: #fff; background: #8b1a1a; cursor: pointer; }
:host([state="diverged"]) .msg { color: #fff; background: rgba(139, 26, 26, 0.75); cursor: pointer; }
:host([state="recovering"]) .msg { color: #fff; background: rgba(17, 17, 17, 0.75); }
:host([state="running"]) .msg, :host([state="paused"]) .msg { display: none; }
`;

/** Built on first use; a constructed sheet belongs to the document of this module's window. */
let sheet: CSSStyleSheet | undefined;

/** The one sheet of this page's elements. */
export function widgetSheet(): CSSStyleSheet {
  if (!sheet) {
    sheet = new CSSStyleSheet();
    sheet.replaceSync(CSS);
  }
  return sheet;
}
