// TypeScript declarations of camo-wasm/worker (worker_client.mjs). SPDX-License-Identifier: MIT
import type { GenerateOptions, GenerateResult } from './camo.js';

export interface CamoWorker {
  generate(options: GenerateOptions): Promise<GenerateResult>;
  terminate(): Promise<number> | void;
}

export function createWorker(): Promise<CamoWorker>;
