import { type ComputeKernelName, KERNEL_NAMES, KERNELS, type KernelName } from './kernels/registry.js';
import { layoutEntries } from './layout.js';
import { type ShaderFacts, shaderConstants, shaderSource } from './shader-source.js';

// Pipelines are keyed by compile-time facts only (kernel, channels, hidden, Laplacian split,
// tunables, target format), which reach the kernels as override constants; grid size, dt, seed and so on are uniforms. The cache lives per
// device, so engines sharing a device share pipelines and nothing is recompiled
// when an engine is recreated.

export interface Tunables {
  /** Workgroup size of the compute kernels (override constants WG_X, WG_Y). */
  readonly workgroup: readonly [number, number];
}

export const DEFAULT_TUNABLES: Tunables = { workgroup: [8, 8] };

export interface KernelPipelines {
  readonly layouts: Readonly<Record<KernelName, GPUBindGroupLayout>>;
  compute(kernel: ComputeKernelName): GPUComputePipeline;
  render(format: GPUTextureFormat): GPURenderPipeline;
}

const caches = new WeakMap<GPUDevice, Map<string, KernelPipelines>>();

export function getPipelines(device: GPUDevice, facts: ShaderFacts, tunables: Tunables): KernelPipelines {
  let perDevice = caches.get(device);
  if (!perDevice) {
    perDevice = new Map();
    caches.set(device, perDevice);
  }
  const key = `${facts.channels}:${facts.hidden}:${facts.laplacianSplit}:${tunables.workgroup.join('x')}`;
  let entry = perDevice.get(key);
  if (!entry) {
    entry = build(device, facts, tunables, key);
    perDevice.set(key, entry);
  }
  return entry;
}

function build(device: GPUDevice, facts: ShaderFacts, tunables: Tunables, key: string): KernelPipelines {
  // A render kernel's bindings are read by its fragment stage (the vertex stage draws one triangle from the vertex index).
  const visibility = (kernel: KernelName): GPUShaderStageFlags => ('compute' in KERNELS[kernel].entry ? GPUShaderStage.COMPUTE : GPUShaderStage.FRAGMENT);
  const layouts = Object.fromEntries(
    KERNEL_NAMES.map((kernel) => [kernel, device.createBindGroupLayout({ label: `nca ${kernel} layout ${key}`, entries: layoutEntries(kernel, visibility(kernel)) })]),
  ) as Record<KernelName, GPUBindGroupLayout>;
  const modules = new Map<KernelName, GPUShaderModule>();
  const module = (kernel: KernelName): GPUShaderModule => {
    let m = modules.get(kernel);
    if (!m) {
      m = device.createShaderModule({ label: `nca ${KERNELS[kernel].file} ${key}`, code: shaderSource(kernel, facts) });
      modules.set(kernel, m);
    }
    return m;
  };
  const computes = new Map<KernelName, GPUComputePipeline>();
  const renders = new Map<GPUTextureFormat, GPURenderPipeline>();
  return {
    layouts,
    compute(kernel) {
      let p = computes.get(kernel);
      if (!p) {
        p = device.createComputePipeline({
          label: `nca ${kernel} pipeline ${key}`,
          layout: device.createPipelineLayout({ label: `nca ${kernel} pipeline layout ${key}`, bindGroupLayouts: [layouts[kernel]] }),
          compute: { module: module(kernel), entryPoint: KERNELS[kernel].entry.compute, constants: shaderConstants(kernel, facts, tunables.workgroup) },
        });
        computes.set(kernel, p);
      }
      return p;
    },
    render(format) {
      let p = renders.get(format);
      if (!p) {
        const { vertex, fragment } = KERNELS.render.entry;
        p = device.createRenderPipeline({
          label: `nca render pipeline ${key} ${format}`,
          layout: device.createPipelineLayout({ label: `nca render pipeline layout ${key}`, bindGroupLayouts: [layouts.render] }),
          vertex: { module: module('render'), entryPoint: vertex },
          fragment: { module: module('render'), entryPoint: fragment, constants: shaderConstants('render', facts, tunables.workgroup), targets: [{ format }] },
          primitive: { topology: 'triangle-list' },
        });
        renders.set(format, p);
      }
      return p;
    },
  };
}
