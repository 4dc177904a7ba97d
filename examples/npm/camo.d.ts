// TypeScript declarations of camo-wasm (camo.mjs). SPDX-License-Identifier: MIT

/** Interleaved RGBA bytes, rows packed (an ImageData is one). */
export interface RgbaImage {
  width: number;
  height: number;
  data: Uint8Array | Uint8ClampedArray;
}

export interface Figure {
  /** The figure; its alpha channel is the mask (nonzero = figure). */
  image: RgbaImage;
  /** Centre of the figure in background pixels. */
  x: number;
  y: number;
  /** Rotation in degrees, counter-clockwise (default 0). */
  angle?: number;
  /** Uniform scale (default 1). */
  scale?: number;
}

export type Difficulty = 'easy' | 'medium' | 'hard';

export interface GenerateOptions {
  background: RgbaImage;
  figures: Figure[];
  /** Default 'medium'. */
  difficulty?: Difficulty;
  /** Integer in [0, 2^53 - 1], default 1: the same inputs and seed give the same image. */
  seed?: number;
  /** Called as the pipeline goes (stage name, fraction in [0, 1]); return false to cancel. */
  onProgress?: (stage: string, fraction: number) => boolean | void;
}

export interface GenerateResult {
  image: { width: number; height: number; data: Uint8ClampedArray };
  /** The image dimmed, every figure outlined. */
  overlay: { width: number; height: number; data: Uint8ClampedArray };
  /** One byte per pixel: 0 = background, k = figure k (in the order given). */
  answerKey: { width: number; height: number; data: Uint8Array };
  /** The pipeline's report: timings, scores, findability per figure, warnings. */
  report: any;
  /** FNV-1a 64 (hex) of the RGB result bytes, as the native tools print it. */
  hash: string;
}

export function generate(options: GenerateOptions): Promise<GenerateResult>;
/** The WebAssembly module (instantiated once, on the first call). */
export function core(): Promise<unknown>;
/** The version of the C++ library inside. */
export const version: string;
