// The demo's Web Worker: loads the WebAssembly build of camo (camo_web.js / camo_web.wasm, from
// examples/web/camo_web.cpp) and runs camo::camouflage() off the page's thread.
//
// Messages in:  {type: 'generate', id, background: {width, height, data}, figure: {...},
//                x, y, angle, scale, difficulty, seed}      (data: RGBA Uint8Array)
//               {type: 'play', id, background, figure, count, scale, seed}, {type: 'hint', id,
//                difficulty}                                 the Play mode (playRun below)
// Messages out: {type: 'ready', ms}                          the module is compiled
//               {type: 'warm', ms, rc}                       the warm-up run is done
//               {type: 'progress', id, stage, fraction}      from Options::context.progress
//               {type: 'result', id, width, height, image, overlay, key, hash, report, ms}
//               {type: 'error', id, message}
/* global createCamo */
'use strict';

importScripts('camo_web.js');

let modulePromise = null;
function camoModule() {
  if (!modulePromise) modulePromise = createCamo();
  return modulePromise;
}

// Warm-up: browsers compile WebAssembly in tiers (baseline code first, optimised code for the
// functions found hot), so a first run is several times slower than the next. One small run on
// a procedural scene right after loading, while the person places the figure, pays for that.
const WARMUP = { width: 112, height: 84 };
let generated = false;

const t0 = performance.now();
camoModule().then(
  (M) => {
    self.postMessage({ type: 'ready', ms: performance.now() - t0 });
    setTimeout(() => {
      if (generated) return;
      const w0 = performance.now();
      const rc = M._camo_web_warmup(WARMUP.width, WARMUP.height);
      self.postMessage({ type: 'warm', ms: performance.now() - w0, rc });
    }, 0);
  },
  (e) => self.postMessage({ type: 'error', id: -1, message: 'cannot load the WebAssembly module: ' + e }));

function copyIn(M, bytes) {
  const p = M._camo_web_alloc(bytes.length);
  if (!p) throw new Error('out of memory for a ' + bytes.length + '-byte input');
  M.HEAPU8.set(bytes, p);
  return p;
}

async function generate(msg) {
  generated = true;
  const M = await camoModule();
  const id = msg.id;
  let lastPost = -1e9, lastStage = '';
  M.onCamoProgress = (stage, fraction) => {
    const now = performance.now();  // at most one message per stage change or 40 ms
    if (stage !== lastStage || now - lastPost >= 40 || fraction >= 1) {
      lastStage = stage;
      lastPost = now;
      self.postMessage({ type: 'progress', id, stage, fraction });
    }
    return true;
  };
  const bg = msg.background, fig = msg.figure;
  let bgPtr = 0, figPtr = 0, rc;
  const start = performance.now();
  try {
    bgPtr = copyIn(M, bg.data);
    figPtr = copyIn(M, fig.data);
    rc = M._camo_web_run(bgPtr, bg.width, bg.height, 4, figPtr, fig.width, fig.height, 4,
                         msg.x, msg.y, msg.angle, msg.scale, msg.difficulty, msg.seed);
  } catch (e) {
    // An abort (out of memory, ...) leaves the module unusable: load a fresh one next time.
    modulePromise = null;
    self.postMessage({ type: 'error', id, message: 'the WebAssembly module stopped: ' + e });
    return;
  } finally {
    M.onCamoProgress = null;
    if (modulePromise) {
      if (bgPtr) M._camo_web_free(bgPtr);
      if (figPtr) M._camo_web_free(figPtr);
    }
  }
  postResult(M, id, rc, performance.now() - start, {});
}

// The result of the last run (or its error) to the page.
function postResult(M, id, rc, ms, extra) {
  if (rc !== 0) {
    self.postMessage({ type: 'error', id, code: rc, message: M.UTF8ToString(M._camo_web_error()) });
    M._camo_web_release();
    return;
  }
  const w = M._camo_web_width(), h = M._camo_web_height();
  const take = (ptr, n) => M.HEAPU8.slice(ptr, ptr + n);
  const image = take(M._camo_web_image(), w * h * 4);
  const overlay = take(M._camo_web_overlay(), w * h * 4);
  const key = take(M._camo_web_key(), w * h);
  const hash = M.UTF8ToString(M._camo_web_hash());
  const report = M.UTF8ToString(M._camo_web_report());
  M._camo_web_release();
  self.postMessage(Object.assign({ type: 'result', id, width: w, height: h, image, overlay, key, hash, report, ms }, extra),
                   [image.buffer, overlay.buffer, key.buffer]);
}

// Play mode: {type: 'play', id, background, figure, count, scale, seed} hides `count` copies of
// the figure where the placement search finds it hides best and runs the game's Session at hard;
// {type: 'hint', id, difficulty} runs the same Session again at that difficulty (only the
// luminance, distractors and synthesis run again). Results carry mode 'play', the difficulty
// and the figures' centres.
async function playRun(msg) {
  generated = true;
  const M = await camoModule();
  const id = msg.id;
  M.onCamoProgress = (stage, fraction) => { self.postMessage({ type: 'progress', id, stage, fraction }); return true; };
  const start = performance.now();
  let rc = 0, bgPtr = 0, figPtr = 0;
  try {
    if (msg.type === 'play') {
      const bg = msg.background, fig = msg.figure;
      bgPtr = copyIn(M, bg.data);
      figPtr = copyIn(M, fig.data);
      rc = M._camo_web_play(bgPtr, bg.width, bg.height, 4, figPtr, fig.width, fig.height, 4, msg.count, msg.scale, msg.seed);
    }
    if (rc === 0) rc = M._camo_web_play_run(msg.type === 'play' ? 2 : msg.difficulty);
  } catch (e) {
    modulePromise = null;
    self.postMessage({ type: 'error', id, message: 'the WebAssembly module stopped: ' + e });
    return;
  } finally {
    M.onCamoProgress = null;
    if (modulePromise) {
      if (bgPtr) M._camo_web_free(bgPtr);
      if (figPtr) M._camo_web_free(figPtr);
    }
  }
  const centres = [];
  for (let i = 0; i < M._camo_web_play_figures(); ++i) centres.push([M._camo_web_play_at(i, 0), M._camo_web_play_at(i, 1)]);
  postResult(M, id, rc, performance.now() - start,
             { mode: 'play', difficulty: msg.type === 'play' ? 2 : msg.difficulty, centres });
}

self.onmessage = (ev) => {
  const msg = ev.data;
  if (msg && msg.type === 'generate') {
    generate(msg).catch((e) => self.postMessage({ type: 'error', id: msg.id, message: String(e) }));
  } else if (msg && (msg.type === 'play' || msg.type === 'hint')) {
    playRun(msg).catch((e) => self.postMessage({ type: 'error', id: msg.id, message: String(e) }));
  }
};
