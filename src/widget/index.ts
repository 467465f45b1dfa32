// Library entry (vite library mode, dist/widget/noise-nca.js): importing it defines <noise-nca>.
import { defineNoiseNca, NoiseNcaElement } from './noise-nca-element.js';

defineNoiseNca();

export { defineNoiseNca, NoiseNcaElement };
export type { WidgetState } from './noise-nca-element.js';
export { parseAttributes, type WidgetConfig } from './attributes.js';

declare global {
  interface HTMLElementTagNameMap {
    'noise-nca': NoiseNcaElement;
  }
}
