// The npm package's test (tools/test_npm.sh runs it in a project that installed the packed
// tarball): a procedural scene through `camo-wasm` and `camo-wasm/worker`, several figures, the
// argument errors, determinism. Writes the scene's pixels to OUT_DIR (bg.rgba, fig.rgba) so the
// script can run the same scene natively, and prints one line `npm-test: {json}` with the hash.
//   node test_package.mjs OUT_DIR
// SPDX-License-Identifier: MIT
import { generate, createGame, warmup, version } from 'camo-wasm';
import { createWorker } from 'camo-wasm/worker';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import assert from 'node:assert/strict';

const out = process.argv[2];
assert.ok(out, 'usage: node test_package.mjs OUT_DIR');

// integer-only pixels: textured hills under a sky, a figure with three tones and an alpha mask
function background(w, h) {
  const data = new Uint8Array(w * h * 4);
  let s = 12345;
  for (let y = 0; y < h; ++y)
    for (let x = 0; x < w; ++x) {
      s = (Math.imul(s, 1103515245) + 12345) >>> 0;
      const ridge = (h / 3 | 0) + ((x * 7) % 23) - ((x / 9 | 0) % 5) * 3;
      const base = y < ridge ? 200 - (y >> 1) : 70 + (((x / 6 | 0) + (y / 5 | 0)) % 4) * 22;
      const v = base + ((s >>> 16) % 24);
      for (let c = 0; c < 3; ++c) data[4 * (y * w + x) + c] = Math.min(255, v + c * 6);
      data[4 * (y * w + x) + 3] = 255;
    }
  return { width: w, height: h, data };
}
function figure(w, h) {
  const data = new Uint8Array(w * h * 4);
  for (let y = 0; y < h; ++y)
    for (let x = 0; x < w; ++x) {
      const u = 2 * x + 1 - w, v = 2 * y + 1 - h;  // in units of half a pixel
      if (u * u * h * h + v * v * w * w > w * w * h * h) continue;
      const eye = (Math.abs(u - (w * 2) / 5) < w / 6 || Math.abs(u + (w * 2) / 5) < w / 6) && Math.abs(v + h / 5) < h / 6;
      const l = eye ? 30 : v > h / 3 ? 120 : 190;
      const i = 4 * (y * w + x);
      data[i] = data[i + 1] = data[i + 2] = l;
      data[i + 3] = 255;
    }
  return { width: w, height: h, data };
}

const bg = background(240, 180), fig = figure(90, 70);
writeFileSync(join(out, 'bg.rgba'), bg.data);
writeFileSync(join(out, 'fig.rgba'), fig.data);
const scene = { x: 110, y: 110, angle: 10, scale: 0.9, difficulty: 'hard', seed: 7 };

// one figure, with progress; twice: the same bytes
const stages = new Set();
const one = await generate({
  background: bg, figures: [{ image: fig, x: scene.x, y: scene.y, angle: scene.angle, scale: scene.scale }],
  difficulty: scene.difficulty, seed: scene.seed, onProgress: (stage) => { stages.add(stage); return true; },
});
assert.equal(one.image.width, 240);
assert.equal(one.image.height, 180);
assert.ok(one.image.data instanceof Uint8ClampedArray && one.image.data.length === 240 * 180 * 4);
assert.ok(one.answerKey.data.length === 240 * 180 && one.answerKey.data.includes(1));
assert.match(one.hash, /^[0-9a-f]{16}$/);
assert.ok(stages.has('synthesis') && stages.has('done'), 'progress stages: ' + [...stages].join(', '));
assert.equal(one.report.figures.length, 1);
const again = await generate({ background: bg, figures: [{ image: fig, x: scene.x, y: scene.y, angle: scene.angle, scale: scene.scale }], difficulty: 'hard', seed: 7 });
assert.equal(again.hash, one.hash, 'same inputs and seed, same image');
const other = await generate({ background: bg, figures: [{ image: fig, x: scene.x, y: scene.y, angle: scene.angle, scale: scene.scale }], difficulty: 'hard', seed: 8 });
assert.notEqual(other.hash, one.hash, 'another seed, another image');

// several figures: each its own id in the answer key and its own report
const two = await generate({
  background: bg, difficulty: 'easy',
  figures: [{ image: fig, x: 60, y: 120, scale: 0.6 }, { image: fig, x: 180, y: 120, scale: 0.6, angle: -20 }],
});
assert.equal(two.report.figures.length, 2);
let left = 0, right = 0;
for (let y = 0; y < 180; ++y)
  for (let x = 0; x < 240; ++x) {
    const k = two.answerKey.data[y * 240 + x];
    if (k === 1) { assert.ok(x < 120, 'figure 1 is on the left'); ++left; }
    if (k === 2) { assert.ok(x >= 120, 'figure 2 is on the right'); ++right; }
  }
assert.ok(left > 100 && right > 100, `answer key pixels ${left}, ${right}`);

// cancelling from the progress callback rejects, and the module stays usable
await assert.rejects(generate({ background: bg, figures: [{ image: fig, x: 110, y: 110 }], onProgress: () => false }), /cancel/i);

// argument errors name the argument and what is allowed
await assert.rejects(generate({ background: bg, figures: [{ image: fig, x: 110, y: 110 }], difficulty: 'extreme' }), /difficulty = "extreme" is not allowed/);
await assert.rejects(generate({ background: { width: 10, height: 10, data: new Uint8Array(10) }, figures: [{ image: fig, x: 1, y: 1 }] }), /background\.data has 10 bytes/);
await assert.rejects(generate({ background: bg, figures: [] }), /figures is not allowed/);
await assert.rejects(generate({ background: bg, figures: [{ image: fig, x: NaN, y: 1 }] }), /figures\[0\]\.x = NaN/);
await assert.rejects(generate({ background: bg, figures: [{ image: fig, x: 110, y: 110 }], seed: -1 }), /seed = -1/);
await assert.rejects(generate({ background: bg, figures: [{ image: fig, x: 110, y: 110, scale: 0 }] }), /scale/);

// the game: the copies where they hide best, hard first, a hint a fast re-run at medium
assert.equal(await warmup(), true);
const gameBg = background(320, 200);
const game = await createGame({ background: gameBg, figure: fig, count: 2, scale: 0.6, seed: 3 });
assert.equal(game.count, 2);
assert.equal(game.centres.length, 2);
const hard = await game.run('hard');
assert.equal(hard.difficulty, 'hard');
assert.equal(hard.report.figures.length, 2);
for (const id of [1, 2]) {
  const [cx, cy] = game.centres[id - 1];
  let n = 0, near = 0;
  for (let y = 0; y < 200; ++y)
    for (let x = 0; x < 320; ++x)
      if (hard.answerKey.data[y * 320 + x] === id) { ++n; if (Math.hypot(x - cx, y - cy) < 60) ++near; }
  assert.ok(n > 100 && near === n, `figure ${id}: ${n} pixels, ${near} near its centre`);
}
const medium = await game.run('medium');
assert.notEqual(medium.hash, hard.hash, 'the hint gives another image');
assert.deepEqual(Array.from(medium.answerKey.data), Array.from(hard.answerKey.data), 'the figures stay where they are');
await assert.rejects(game.run('trivial'), /difficulty = "trivial" is not allowed/);
await assert.rejects(createGame({ background: gameBg, figure: fig, count: 9 }), /count = 9 is not allowed/);

// the Worker wrapper: the same bytes off the main thread, with progress
const w = await createWorker();
let progress = 0;
const viaWorker = await w.generate({
  background: bg, figures: [{ image: fig, x: scene.x, y: scene.y, angle: scene.angle, scale: scene.scale }],
  difficulty: scene.difficulty, seed: scene.seed, onProgress: () => { ++progress; },
});
await w.terminate();
assert.equal(viaWorker.hash, one.hash, 'the worker gives the same image');
assert.ok(progress > 0, 'the worker reports progress');

console.log('npm-test: ' + JSON.stringify({ version, hash: one.hash, bg: [240, 180], fig: [90, 70], ...scene,
  stages: stages.size, two: [left, right], worker_progress: progress, game: [hard.hash, medium.hash] }));
