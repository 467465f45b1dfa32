// Every failure the runtime reports is one of these classes, so a host can branch on
// `instanceof` instead of parsing messages.

/** Base class of every error thrown by this runtime. */
export class NcaError extends Error {
  override name = 'NcaError';
}

/** A model.json violates docs/model-format.md; `field` is the JSON path of the offender. */
export class ModelFormatError extends NcaError {
  override name = 'ModelFormatError';
  constructor(
    readonly field: string,
    message: string,
  ) {
    super(`${field}: ${message}`);
  }
}

/** `format` or `version` is not one this reader knows; readers refuse rather than guess. */
export class UnsupportedVersionError extends ModelFormatError {
  override name = 'UnsupportedVersionError';
}

/** A field has the wrong JSON type (string where a number belongs, and so on). */
export class ModelTypeError extends ModelFormatError {
  override name = 'ModelTypeError';
}

/** A number is outside its allowed range, or a size exceeds the reader's caps. */
export class ModelRangeError extends ModelFormatError {
  override name = 'ModelRangeError';
}

/** A weight tensor's declared shape disagrees with channels / hidden. */
export class ModelShapeError extends ModelFormatError {
  override name = 'ModelShapeError';
}

/** Base64 data is malformed or decodes to the wrong number of bytes (e.g. truncated). */
export class ModelDataError extends ModelFormatError {
  override name = 'ModelDataError';
}

/** A weight is NaN or infinite. */
export class NonFiniteWeightError extends ModelFormatError {
  override name = 'NonFiniteWeightError';
  constructor(
    field: string,
    readonly index: number,
  ) {
    super(field, `value ${index} is not finite`);
  }
}

/** An engine option is invalid (unknown solver, bad grid size, map of the wrong length...). */
export class EngineConfigError extends NcaError {
  override name = 'EngineConfigError';
  constructor(
    readonly option: string,
    message: string,
  ) {
    super(`${option}: ${message}`);
  }
}

/** The engine was used after destroy(). */
export class EngineDestroyedError extends NcaError {
  override name = 'EngineDestroyedError';
  constructor(what: string) {
    super(`${what}: the engine has been destroyed`);
  }
}

/** `navigator.gpu` is missing: this environment has no WebGPU at all. */
export class WebGPUUnavailableError extends NcaError {
  override name = 'WebGPUUnavailableError';
}

/** WebGPU exists but requestAdapter() returned null or failed. */
export class NoAdapterError extends NcaError {
  override name = 'NoAdapterError';
}

/** The GPU device was lost (before or while the engine used it). */
export class DeviceLostError extends NcaError {
  override name = 'DeviceLostError';
  constructor(
    readonly reason: string,
    message: string,
  ) {
    super(message);
  }
}

/** The CPU engine needs the exported field.onnx, and none was given. */
/**
 * An engine could not start for a reason of the platform, not of the model or the options:
 * onnxruntime-web's wasm refused (a Content-Security-Policy without 'wasm-unsafe-eval', a
 * blocked worker, out of memory), or the WebGPU engine's device refused its buffers or
 * pipelines. `cause` holds what the platform threw. Under backend 'auto' the other engine is
 * tried next.
 */
export class EngineStartError extends NcaError {
  override name = 'EngineStartError';
  constructor(
    readonly backend: 'webgpu' | 'cpu',
    message: string,
    options?: { cause?: unknown },
  ) {
    super(message, options);
  }
}

export class OnnxMissingError extends NcaError {
  override name = 'OnnxMissingError';
}

/** A network or HTTP failure while fetching a file (model.json, field.onnx, a thumbnail, a manifest). */
export class ModelFetchError extends NcaError {
  override name = 'ModelFetchError';
  constructor(
    readonly url: string,
    message: string,
    /** The HTTP status of a response that was not ok; undefined for network and body failures. */
    readonly status?: number,
  ) {
    super(`${url}: ${message}`);
  }
}

/**
 * A file did not arrive within its deadline (a server that stalls after its headers, or sends
 * a byte a second): the request is aborted, so a page never waits forever for a model.
 */
export class FetchTimeoutError extends ModelFetchError {
  override name = 'FetchTimeoutError';
  constructor(
    url: string,
    readonly timeoutMs: number,
  ) {
    super(url, `not received within ${timeoutMs / 1000} s (the request was aborted)`);
  }
}

/**
 * A file is larger than its cap (MODEL_LIMITS): refused from its Content-Length, or as soon as
 * the bytes read pass the cap, so no more than the cap is ever held. `size` is the declared
 * length, or the bytes read when the cap was passed (the file is at least that long).
 */
export class FileTooLargeError extends ModelFetchError {
  override name = 'FileTooLargeError';
  constructor(
    url: string,
    readonly cap: number,
    readonly size: number,
    declared: boolean,
  ) {
    super(url, `${declared ? `Content-Length ${size} bytes exceeds` : `more than ${cap} bytes, over`} the cap of ${cap} bytes`);
  }
}

/**
 * A file reference (files.onnx, files.thumbnail, a manifest's path or thumbnail) is not a plain
 * relative path inside its folder, or does not resolve inside the folder on the same origin.
 */
export class FileReferenceError extends ModelFormatError {
  override name = 'FileReferenceError';
}

/** field.onnx's SHA-256 is not the one model.json records in files.onnx_sha256. */
export class OnnxDigestError extends ModelFormatError {
  override name = 'OnnxDigestError';
  constructor(
    readonly expected: string,
    readonly actual: string,
  ) {
    super('files.onnx_sha256', `field.onnx has SHA-256 ${actual}, model.json records ${expected}`);
  }
}

/**
 * field.onnx is not a well-formed ONNX file, or its graph is not the field graph of model.json
 * (inputs, outputs, operators, initializer shapes and values; docs/model-format.md).
 */
export class OnnxGraphError extends ModelFormatError {
  override name = 'OnnxGraphError';
  constructor(message: string) {
    super('files.onnx', message);
  }
}

/**
 * An adaptive solver would retry a rejected step below its dtMin (the state is left at the
 * last accepted step; the engine reports it as 'diverged' with reason 'stepsize').
 */
export class StepSizeTooSmallError extends NcaError {
  override name = 'StepSizeTooSmallError';
  constructor(
    readonly solver: string,
    readonly time: number,
    readonly error: number,
    readonly dt: number,
    readonly rtol: number,
    readonly atol: number,
    readonly dtMin: number,
  ) {
    super(
      `${solver}: the step size would fall below dtMin = ${dtMin} at t = ${time.toPrecision(6)} (error ${error.toPrecision(3)} x the tolerance at dt = ${dt.toPrecision(3)}, rtol ${rtol}, atol ${atol})`,
    );
  }
}
