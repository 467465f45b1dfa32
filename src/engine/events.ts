// A minimal typed event emitter: engines run in Node (tests, benchmarks) as well as in
// pages, so they do not depend on DOM EventTarget/CustomEvent.

export type Listener<T> = (event: T) => void;

export class Emitter<Events extends { readonly [K in keyof Events]: unknown }> {
  private readonly listeners = new Map<keyof Events, Set<Listener<never>>>();

  /** Subscribes; returns the unsubscribe function. */
  on<K extends keyof Events>(type: K, listener: Listener<Events[K]>): () => void {
    let set = this.listeners.get(type);
    if (!set) {
      set = new Set();
      this.listeners.set(type, set);
    }
    set.add(listener as Listener<never>);
    return () => set.delete(listener as Listener<never>);
  }

  emit<K extends keyof Events>(type: K, event: Events[K]): void {
    const set = this.listeners.get(type);
    if (!set) return;
    for (const l of [...set]) (l as Listener<Events[K]>)(event);
  }

  clear(): void {
    this.listeners.clear();
  }
}
