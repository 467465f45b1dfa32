import type { AttributeProblem } from './attributes.js';

// Which bad attributes an element has reported. An element validates all its attributes
// on every change, and in static HTML it sees one attributeChangedCallback per attribute
// before connectedCallback; reporting every problem of every pass would repeat each one.
// An element reports a problem once per attribute and value: again only after the value
// changed (to another bad one) or the attribute was fine in between.

export class ReportedProblems {
  /** attribute -> the bad value that was reported. */
  private readonly seen = new Map<string, string | null>();

  /** The problems of this pass not reported yet; attributes now fine (or changed) are forgotten. */
  fresh(problems: readonly AttributeProblem[]): AttributeProblem[] {
    const now = new Map(problems.map((p) => [p.attribute, p.value] as const));
    for (const [attribute, value] of [...this.seen]) {
      if (!now.has(attribute) || now.get(attribute) !== value) this.seen.delete(attribute);
    }
    const out = problems.filter((p) => !this.seen.has(p.attribute));
    for (const p of out) this.seen.set(p.attribute, p.value);
    return out;
  }
}
