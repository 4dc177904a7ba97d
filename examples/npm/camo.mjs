// camo-wasm: camouflage images in JavaScript (the WebAssembly build of the camo C++ library).
//
//   import { generate } from 'camo-wasm';
//   const { image, answerKey, report, hash } = await generate({
//     background: { width, height, data },              // RGBA bytes (ImageData works)
//     figures: [{ image: { width, height, data }, x, y, angle: 0, scale: 1 }],  // alpha = mask
//     difficulty: 'medium',                             // 'easy' | 'medium' | 'hard'
//     seed: 1,                                          // same inputs + seed = same image
//     onProgress: (stage, fraction) => true,            // optional; return false to cancel
//   });
//
// image: { width, height, data: Uint8ClampedArray RGBA } (new ImageData(image.data, image.width)
// in a browser); answerKey: { width, height, data: Uint8Array }, 0 = background, k = figure k;
// overlay: the image dimmed with every figure outlined; report: the pipeline's report (parsed
// JSON); hash: FNV-1a 64 of the RGB result bytes, as the native library's tools print it.
// Errors reject with an Error whose message names the argument and what is allowed.
// SPDX-License-Identifier: MIT
import createCamoCore from './camo_core.mjs';

let corePromise = null;

/** The WebAssembly module, instantiated once and shared by every call. */
export function core() {
  if (!corePromise) corePromise = createCamoCore();
  return corePromise;
}

const DIFFICULTIES = { easy: 0, medium: 1, hard: 2 };

function checkImage(img, name) {
  if (!img || typeof img !== 'object') throw new TypeError(`${name} is missing: give { width, height, data }`);
  const { width, height, data } = img;
  if (!Number.isInteger(width) || !Number.isInteger(height) || width < 1 || height < 1)
    throw new RangeError(`${name}.width = ${width}, ${name}.height = ${height} are not allowed: must be integers >= 1`);
  if (!data || typeof data.length !== 'number' || !(data instanceof Uint8Array || data instanceof Uint8ClampedArray))
    throw new TypeError(`${name}.data is not allowed: must be a Uint8Array or Uint8ClampedArray of RGBA bytes`);
  if (data.length !== width * height * 4)
    throw new RangeError(`${name}.data has ${data.length} bytes: ${width}x${height} RGBA needs ${width * height * 4}`);
}

function copyIn(M, bytes, owned) {
  const p = M._camo_web_alloc(bytes.length);
  if (!p) throw new Error(`out of memory for a ${bytes.length}-byte input`);
  owned.push(p);
  M.HEAPU8.set(bytes, p);
  return p;
}

/** Hides the figures in the background; see the file comment. */
export async function generate(options) {
  const o = options || {};
  checkImage(o.background, 'background');
  const figures = o.figures;
  if (!Array.isArray(figures) || figures.length === 0)
    throw new TypeError('figures is not allowed: must be a non-empty array of { image, x, y, angle?, scale? }');
  figures.forEach((f, i) => {
    checkImage(f && f.image, `figures[${i}].image`);
    for (const k of ['x', 'y'])
      if (!Number.isFinite(f[k])) throw new TypeError(`figures[${i}].${k} = ${f[k]} is not allowed: must be a finite number`);
    for (const k of ['angle', 'scale'])
      if (f[k] !== undefined && !Number.isFinite(f[k]))
        throw new TypeError(`figures[${i}].${k} = ${f[k]} is not allowed: must be a finite number`);
  });
  const difficulty = o.difficulty === undefined ? 'medium' : o.difficulty;
  if (!(difficulty in DIFFICULTIES))
    throw new RangeError(`difficulty = ${JSON.stringify(difficulty)} is not allowed: must be 'easy', 'medium' or 'hard'`);
  const seed = o.seed === undefined ? 1 : o.seed;
  if (!Number.isSafeInteger(seed) || seed < 0)
    throw new RangeError(`seed = ${seed} is not allowed: must be an integer in [0, 2^53 - 1]`);
  if (o.onProgress !== undefined && typeof o.onProgress !== 'function')
    throw new TypeError('onProgress is not allowed: must be a function (stage, fraction) -> boolean');

  const M = await core();
  const owned = [];
  M.onCamoProgress = o.onProgress ? (stage, fraction) => o.onProgress(stage, fraction) !== false : undefined;
  try {
    const failed = () => new Error(M.UTF8ToString(M._camo_web_error()));
    const bg = o.background;
    if (M._camo_web_scene(copyIn(M, bg.data, owned), bg.width, bg.height, 4) !== 0) throw failed();
    for (const f of figures) {
      const im = f.image;
      const id = M._camo_web_scene_figure(copyIn(M, im.data, owned), im.width, im.height, 4, f.x, f.y,
        f.angle === undefined ? 0 : f.angle, f.scale === undefined ? 1 : f.scale);
      if (id < 0) throw failed();
    }
    if (M._camo_web_scene_run(DIFFICULTIES[difficulty], seed) !== 0) throw failed();
    return takeResult(M);
  } finally {
    for (const p of owned) M._camo_web_free(p);
    M._camo_web_release();
    M.onCamoProgress = undefined;
  }
}

// The module's last result as generate() returns it.
function takeResult(M) {
  const width = M._camo_web_width(), height = M._camo_web_height(), n = width * height;
  const copy = (ptr, bytes, Type) => new Type(M.HEAPU8.slice(ptr, ptr + bytes).buffer);
  return {
    image: { width, height, data: copy(M._camo_web_image(), 4 * n, Uint8ClampedArray) },
    overlay: { width, height, data: copy(M._camo_web_overlay(), 4 * n, Uint8ClampedArray) },
    answerKey: { width, height, data: copy(M._camo_web_key(), n, Uint8Array) },
    report: JSON.parse(M.UTF8ToString(M._camo_web_report())),
    hash: M.UTF8ToString(M._camo_web_hash()),
  };
}

/**
 * A hidden-object game: `count` copies of the figure hidden where the placement search finds it
 * hides best (clear of each other), in a Session kept for re-runs. game.run(difficulty) makes
 * the image ('hard' first, then easier as hints: a re-run is fast, only the luminance,
 * distractors and synthesis run again); game.centres are the copies' centres. One game per
 * module: a new createGame() replaces the last.
 */
export async function createGame(options) {
  const o = options || {};
  checkImage(o.background, 'background');
  checkImage(o.figure, 'figure');
  const count = o.count === undefined ? 2 : o.count;
  if (!Number.isInteger(count) || count < 1 || count > 8) throw new RangeError(`count = ${count} is not allowed: must be an integer in [1, 8]`);
  const scale = o.scale === undefined ? 1 : o.scale;
  if (!Number.isFinite(scale) || !(scale > 0)) throw new RangeError(`scale = ${scale} is not allowed: must be a finite number > 0`);
  const seed = o.seed === undefined ? 1 : o.seed;
  if (!Number.isSafeInteger(seed) || seed < 0) throw new RangeError(`seed = ${seed} is not allowed: must be an integer in [0, 2^53 - 1]`);
  const M = await core();
  const owned = [];
  M.onCamoProgress = o.onProgress ? (stage, fraction) => o.onProgress(stage, fraction) !== false : undefined;
  let centres;
  try {
    const bg = o.background, fig = o.figure;
    const rc = M._camo_web_play(copyIn(M, bg.data, owned), bg.width, bg.height, 4, copyIn(M, fig.data, owned), fig.width,
      fig.height, 4, count, scale, seed);
    if (rc !== 0) throw new Error(M.UTF8ToString(M._camo_web_error()));
    centres = [];
    for (let i = 0; i < M._camo_web_play_figures(); ++i) centres.push([M._camo_web_play_at(i, 0), M._camo_web_play_at(i, 1)]);
  } finally {
    for (const p of owned) M._camo_web_free(p);
    M.onCamoProgress = undefined;
  }
  return {
    count: centres.length,
    centres,
    /** The image at this difficulty ('easy' | 'medium' | 'hard'): generate()'s result and `difficulty`. */
    async run(difficulty, runOptions) {
      if (!(difficulty in DIFFICULTIES))
        throw new RangeError(`difficulty = ${JSON.stringify(difficulty)} is not allowed: must be 'easy', 'medium' or 'hard'`);
      const onProgress = runOptions && runOptions.onProgress;
      M.onCamoProgress = onProgress ? (stage, fraction) => onProgress(stage, fraction) !== false : undefined;
      try {
        if (M._camo_web_play_run(DIFFICULTIES[difficulty]) !== 0) throw new Error(M.UTF8ToString(M._camo_web_error()));
        return Object.assign(takeResult(M), { difficulty });
      } finally {
        M._camo_web_release();
        M.onCamoProgress = undefined;
      }
    },
  };
}

/**
 * One throw-away run on a small procedural scene. Browsers compile WebAssembly in tiers, so a
 * first real run is several times slower than the next: call this while the user is busy.
 */
export async function warmup(width = 112, height = 84) {
  const M = await core();
  return M._camo_web_warmup(width, height) === 0;
}

/** The version of the C++ library inside. */
export const version = '@CAMO_VERSION@';
