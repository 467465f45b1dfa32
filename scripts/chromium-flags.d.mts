export declare const CHROMIUM_PATH: string;
export declare const COMMON_FLAGS: readonly string[];
export declare const SWIFTSHADER_WEBGPU_FLAGS: readonly string[];
