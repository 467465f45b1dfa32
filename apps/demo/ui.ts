// The page's elements (index.html), looked up once.

const $ = <T extends HTMLElement>(id: string): T => {
  const el = document.getElementById(id);
  if (!el) throw new Error(`#${id} is missing from index.html`);
  return el as T;
};

export function findUi() {
  return {
    status: $<HTMLParagraphElement>('status'),
    urlNotice: $<HTMLParagraphElement>('url-notice'),
    app: $<HTMLElement>('app'),
    modelList: $<HTMLDivElement>('model-list'),
    boxes: [$<HTMLDivElement>('box-a'), $<HTMLDivElement>('box-b')] as const,
    labels: [$<HTMLSpanElement>('label-a'), $<HTMLSpanElement>('label-b')] as const,
    modelLabels: [$<HTMLSpanElement>('model-a'), $<HTMLSpanElement>('model-b')] as const,
    divs: [$<HTMLSpanElement>('div-a'), $<HTMLSpanElement>('div-b')] as const,
    adaptive: [$<HTMLSpanElement>('adaptive-a'), $<HTMLSpanElement>('adaptive-b')] as const,
    panelB: $<HTMLElement>('panel-b'),
    panelTarget: $<HTMLElement>('panel-target'),
    targetImage: $<HTMLImageElement>('target-image'),
    targetCaption: $<HTMLElement>('target-caption'),
    showTarget: $<HTMLInputElement>('show-target'),
    engineInfo: $<HTMLSpanElement>('engine-info'),
    engineSummary: $<HTMLElement>('engine-summary'),
    loading: $<HTMLParagraphElement>('loading'),
    loadingText: $<HTMLSpanElement>('loading-text'),
    stepCount: $<HTMLOutputElement>('step-count'),
    fps: $<HTMLOutputElement>('fps'),
    sps: $<HTMLOutputElement>('sps'),
    play: $<HTMLButtonElement>('play'),
    step: $<HTMLButtonElement>('step'),
    seed: $<HTMLInputElement>('seed'),
    reset: $<HTMLButtonElement>('reset'),
    snapshot: $<HTMLButtonElement>('snapshot'),
    record: $<HTMLButtonElement>('record'),
    recordTime: $<HTMLOutputElement>('record-time'),
    recordStatus: $<HTMLParagraphElement>('record-status'),
    modelFiles: $<HTMLInputElement>('model-files'),
    modelFolder: $<HTMLInputElement>('model-folder'),
    modelUrlForm: $<HTMLFormElement>('model-url-form'),
    modelUrl: $<HTMLInputElement>('model-url'),
    userModelStatus: $<HTMLParagraphElement>('user-model-status'),
    solver: $<HTMLSelectElement>('solver'),
    dt: $<HTMLInputElement>('dt'),
    dtValue: $<HTMLOutputElement>('dt-value'),
    dtHint: $<HTMLElement>('dt-hint'),
    rtolRow: $<HTMLLabelElement>('rtol-row'),
    rtol: $<HTMLInputElement>('rtol'),
    rtolValue: $<HTMLOutputElement>('rtol-value'),
    spf: $<HTMLInputElement>('spf'),
    autoReset: $<HTMLInputElement>('autoreset'),
    size: $<HTMLSelectElement>('size'),
    zoom: $<HTMLSelectElement>('zoom'),
    dx: $<HTMLInputElement>('dx'),
    dy: $<HTMLInputElement>('dy'),
    rotation: $<HTMLInputElement>('rotation'),
    rotationValue: $<HTMLOutputElement>('rotation-value'),
    alignment: $<HTMLSelectElement>('alignment'),
    view: $<HTMLSelectElement>('view'),
    brush: $<HTMLInputElement>('brush'),
    brushRadius: $<HTMLInputElement>('brush-radius'),
    backend: $<HTMLSelectElement>('backend'),
    compare: $<HTMLInputElement>('compare'),
    solver2: $<HTMLSelectElement>('solver2'),
    dt2: $<HTMLInputElement>('dt2'),
    dt2Value: $<HTMLOutputElement>('dt2-value'),
    dt2Hint: $<HTMLElement>('dt2-hint'),
  };
}

export type Ui = ReturnType<typeof findUi>;
