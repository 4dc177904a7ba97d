// The demo's Web Worker (a module worker): runs the npm package camo-wasm (camo.mjs and
// camo_core.mjs, from examples/npm/ and examples/web/camo_web.cpp) off the page's thread.
//
// Messages in:  {type: 'generate', id, background: {width, height, data}, figure: {...},
//                x, y, angle, scale, difficulty, seed}      (data: RGBA Uint8Array)
//               {type: 'play', id, background, figure, count, scale, seed}: a new game (the
//                package's createGame), its first image at hard
//               {type: 'hint', id, difficulty}: the game's image at that difficulty
// Messages out: {type: 'ready', ms}                          the module is compiled
//               {type: 'warm', ms, rc}                       the warm-up run is done
//               {type: 'progress', id, stage, fraction}      from Options::context.progress
//               {type: 'result', id, width, height, image, overlay, key, hash, report, ms,
//                [mode: 'play', difficulty, centres]}
//               {type: 'error', id, message}
import { core, generate, createGame, warmup } from './camo.mjs';

const DIFFICULTIES = ['easy', 'medium', 'hard'];
let generated = false, game = null;

// Warm-up: browsers compile WebAssembly in tiers (baseline code first, optimised code for the
// functions found hot), so a first run is several times slower than the next. One small run on
// a procedural scene right after loading, while the person places the figure, pays for that.
const t0 = performance.now();
core().then(
  () => {
    self.postMessage({ type: 'ready', ms: performance.now() - t0 });
    setTimeout(async () => {
      if (generated) return;
      const w0 = performance.now();
      const ok = await warmup(112, 84);
      self.postMessage({ type: 'warm', ms: performance.now() - w0, rc: ok ? 0 : 1 });
    }, 0);
  },
  (e) => self.postMessage({ type: 'error', id: -1, message: 'cannot load the WebAssembly module: ' + e }));

// progress to the page: at most one message per stage change or 40 ms
function progressFor(id) {
  let lastPost = -1e9, lastStage = '';
  return (stage, fraction) => {
    const now = performance.now();
    if (stage !== lastStage || now - lastPost >= 40 || fraction >= 1) {
      lastStage = stage;
      lastPost = now;
      self.postMessage({ type: 'progress', id, stage, fraction });
    }
    return true;
  };
}

function post(id, r, ms, extra) {
  const image = new Uint8Array(r.image.data.buffer), overlay = new Uint8Array(r.overlay.data.buffer);
  const key = r.answerKey.data;
  self.postMessage(Object.assign({ type: 'result', id, width: r.image.width, height: r.image.height, image, overlay, key,
                                   hash: r.hash, report: JSON.stringify(r.report), ms }, extra),
                   [image.buffer, overlay.buffer, key.buffer]);
}

async function run(msg) {
  generated = true;
  const id = msg.id, onProgress = progressFor(id), start = performance.now();
  if (msg.type === 'generate') {
    const r = await generate({ background: msg.background, difficulty: DIFFICULTIES[msg.difficulty], seed: msg.seed,
                               figures: [{ image: msg.figure, x: msg.x, y: msg.y, angle: msg.angle, scale: msg.scale }],
                               onProgress });
    post(id, r, performance.now() - start, {});
    return;
  }
  if (msg.type === 'play') {
    game = await createGame({ background: msg.background, figure: msg.figure, count: msg.count, scale: msg.scale,
                              seed: msg.seed, onProgress });
  }
  if (!game) throw new Error('no game: press Play first');
  const difficulty = msg.type === 'play' ? 2 : msg.difficulty;
  const r = await game.run(DIFFICULTIES[difficulty], { onProgress });
  post(id, r, performance.now() - start, { mode: 'play', difficulty, centres: game.centres });
}

self.onmessage = (ev) => {
  const msg = ev.data;
  if (msg && (msg.type === 'generate' || msg.type === 'play' || msg.type === 'hint'))
    run(msg).catch((e) => self.postMessage({ type: 'error', id: msg.id, message: String(e && e.message ? e.message : e) }));
};
