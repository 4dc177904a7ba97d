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

export interface GameOptions {
  background: RgbaImage;
  /** Hidden `count` times (default 2, at most 8) where it hides best; alpha = mask. */
  figure: RgbaImage;
  count?: number;
  /** The figure's scale (default 1). */
  scale?: number;
  seed?: number;
  onProgress?: (stage: string, fraction: number) => boolean | void;
}

export interface Game {
  /** The copies placed (fewer than asked when the background has no room). */
  count: number;
  /** Their centres in background pixels, in answer-key order (figure k is centres[k - 1]). */
  centres: [number, number][];
  /** The image at a difficulty: hard first, easier as hints (a fast re-run of the same Session). */
  run(difficulty: Difficulty, options?: { onProgress?: (stage: string, fraction: number) => boolean | void }):
    Promise<GenerateResult & { difficulty: Difficulty }>;
}

/** A hidden-object game (one per module: a new one replaces the last). */
export function createGame(options: GameOptions): Promise<Game>;
/** One throw-away run on a small procedural scene (browsers optimise WebAssembly once it has run). */
export function warmup(width?: number, height?: number): Promise<boolean>;
/** The WebAssembly module (instantiated once, on the first call). */
export function core(): Promise<unknown>;
/** The version of the C++ library inside. */
export const version: string;
