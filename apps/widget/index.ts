// Library entry (vite library mode, dist/widget/noise-nca.js): importing it defines <noise-nca>.
import { defineNoiseNca, NoiseNcaElement } from './noise-nca-element.js';

defineNoiseNca();

export { type AttributeProblem, parseAttributes, type WidgetConfig } from './attributes.js';
export type { WidgetErrorDetail, WidgetState } from './noise-nca-element.js';
export { defineNoiseNca, NoiseNcaElement };

declare global {
  interface HTMLElementTagNameMap {
    'noise-nca': NoiseNcaElement;
  }
}
