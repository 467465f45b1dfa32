import type { DemoApp } from './app.js';

// "Copy link": the current view's URL (every control is in it, url-state.ts) to the clipboard,
// and a line saying it was copied, or why it was not (no clipboard, or the browser refused).

export function wireCopyLink(app: DemoApp): void {
  const { copyLink, copyLinkStatus } = app.ui;
  copyLink.addEventListener('click', async () => {
    const url = location.href;
    try {
      if (!navigator.clipboard) throw new Error('this page has no clipboard access (it needs https or localhost)');
      await navigator.clipboard.writeText(url);
      copyLinkStatus.textContent = 'Link copied: it opens this view.';
      copyLinkStatus.dataset['kind'] = 'info';
    } catch (e) {
      copyLinkStatus.textContent = `The link could not be copied (${e instanceof Error ? e.message : String(e)}); the address bar holds it.`;
      copyLinkStatus.dataset['kind'] = 'error';
    }
  });
}
