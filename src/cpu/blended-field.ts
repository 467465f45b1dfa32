import type { ScalarOrMap } from '../engine/params.js';
import type { OrtField } from './ort-field.js';

/**
 * The CPU engine's field: the model's own (an OrtField), or blended with a partner model's,
 * (1 - a) f(s) + a f_partner(s) in every cell (docs/method.md, "Blending two models"). Both
 * fields perceive with the same spacings and angle: a partner takes the model's. An amount of exactly 0 everywhere skips the partner: the model alone, bit for bit.
 */
export class BlendedOrtField {
  private partner: OrtField | undefined;
  /** The amount per cell (H x W); undefined when it is 0 everywhere. */
  private amount: Float32Array | undefined;

  constructor(
    private readonly own: OrtField,
    private readonly plane: number,
  ) {}

  /** The threads onnxruntime-web computes the field with (both models share the page's). */
  get threads(): OrtField['threads'] {
    return this.own.threads;
  }

  /** Replaces the partner (the old one is released first, so a failed start leaves none). */
  async setPartner(create: (() => Promise<OrtField>) | undefined): Promise<void> {
    const old = this.partner;
    this.partner = undefined;
    await old?.release();
    if (!create) return;
    const partner = await create();
    partner.matchInputs(this.own);
    this.partner = partner;
  }

  /** A validated amount in [0, 1]: a scalar or an H x W map. */
  setAmount(amount: ScalarOrMap): void {
    if (typeof amount === 'number') {
      this.amount = amount === 0 ? undefined : new Float32Array(this.plane).fill(amount);
      return;
    }
    this.amount = amount.some((a) => a !== 0) ? amount : undefined;
  }

  setInverseSpacing(invDx: Float32Array, invDy: Float32Array): void {
    this.own.setInverseSpacing(invDx, invDy);
    this.partner?.setInverseSpacing(invDx, invDy);
  }

  setAngle(angle: Float32Array): void {
    this.own.setAngle(angle);
    this.partner?.setAngle(angle);
  }

  /** f(input), blended when there is a partner and some amount; a fresh array the caller may keep (OrtField.evaluate). */
  async evaluate(input: Float32Array): Promise<Float32Array> {
    const own = await this.own.evaluate(input);
    const { partner, amount } = this;
    if (!partner || !amount) return own;
    blendInto(own, await partner.evaluate(input), amount, this.plane);
    return own;
  }

  /** Frees both sessions; idempotent. */
  async release(): Promise<void> {
    await Promise.all([this.own.release(), this.partner?.release()]);
  }
}

/** own = (1 - a) own + a other per cell (a: one H x W map; own and other C x H x W), in place. */
export function blendInto(own: Float32Array, other: Float32Array, amount: Float32Array, plane: number): void {
  for (let off = 0; off < own.length; off += plane) {
    for (let p = 0; p < plane; p++) {
      const a = amount[p] as number;
      own[off + p] = (1 - a) * (own[off + p] as number) + a * (other[off + p] as number);
    }
  }
}
