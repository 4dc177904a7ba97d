// The demo page: decodes the images in the browser (createImageBitmap + OffscreenCanvas, so the
// WebAssembly side needs no image library), lets a person place the figure (drag, rotation and
// scale sliders), and hands the pixels to worker.js, which runs camo there. The page never
// blocks: progress comes back from the library's progress callback through the worker.
//
// For scripted tests the page exposes window.camoApp (state, ready, lastResult, ...).
'use strict';

(() => {
  const $ = (id) => document.getElementById(id);
  const scene = $('scene'), resultCanvas = $('result');
  const sctx = scene.getContext('2d'), rctx = resultCanvas.getContext('2d');
  const DIFFICULTIES = ['easy', 'medium', 'hard'];
  const MAX_BACKGROUND_SIDE = 1600, MAX_FIGURE_SIDE = 1200;  // larger inputs are scaled down
  const SAMPLE = { background: 'assets/background.png', figure: 'assets/cat_face.png',
                   x: 150, y: 182, angle: 0, scale: 0.6 };  // the `camo demo` scene

  const state = {
    background: null,  // {width, height, data (RGBA Uint8Array), bitmap}
    figure: null,
    x: SAMPLE.x, y: SAMPLE.y, angle: SAMPLE.angle, scale: SAMPLE.scale,
    difficulty: 1, seed: 1,
    workerReady: false, busy: false, runId: 0,
    result: null,      // {width, height, image, overlay, key, hash, report, ms}
    revealed: false,
    game: null,        // Play mode: {count, found: [bool], misses, hints, difficulty, startMs, solvedMs}
  };
  const app = { state, lastResult: null, lastError: null, progress: [], timings: {} };
  window.camoApp = app;
  const tStart = performance.now();

  // ------------------------------------------------------------------------------------------
  // status line and progress bar
  function setStatus(text, isError) {
    $('status').textContent = text;
    $('status').classList.toggle('error', !!isError);
    if (isError) app.lastError = text;
  }
  function updateButtons() {
    $('generate').disabled = !(state.workerReady && state.background && state.figure) || state.busy;
    $('play').disabled = $('generate').disabled;
    const g = state.game;
    $('hint').disabled = !g || state.busy || g.difficulty === 0 || g.found.every((f) => f);
    resultCanvas.classList.toggle('playing', !!g && !state.busy);
    $('reveal').disabled = !state.result;
    $('reveal').setAttribute('aria-pressed', String(state.revealed));
    $('reveal').textContent = state.revealed ? 'Hide answer' : 'Reveal answer';
  }

  // ------------------------------------------------------------------------------------------
  // decoding: any format the browser reads; pixels as stored (no colour management, alpha not
  // premultiplied by createImageBitmap; the 2-D canvas keeps opaque pixels exact)
  async function decode(source, maxSide) {
    const blob = typeof source === 'string' ? await (await fetch(source)).blob() : source;
    let bitmap = await createImageBitmap(blob, { premultiplyAlpha: 'none', colorSpaceConversion: 'none' });
    let note = '';
    const side = Math.max(bitmap.width, bitmap.height);
    if (side > maxSide) {
      const k = maxSide / side;
      const w = Math.max(1, Math.round(bitmap.width * k)), h = Math.max(1, Math.round(bitmap.height * k));
      note = ` (scaled from ${bitmap.width}x${bitmap.height} to ${w}x${h})`;
      bitmap = await createImageBitmap(bitmap, { resizeWidth: w, resizeHeight: h, resizeQuality: 'high',
                                                 premultiplyAlpha: 'none', colorSpaceConversion: 'none' });
    }
    const c = new OffscreenCanvas(bitmap.width, bitmap.height);
    const ctx = c.getContext('2d', { willReadFrequently: true });
    ctx.drawImage(bitmap, 0, 0);
    const data = new Uint8Array(ctx.getImageData(0, 0, bitmap.width, bitmap.height).data.buffer);
    return { width: bitmap.width, height: bitmap.height, data, bitmap, note };
  }
  function hasTransparency(img) {
    for (let i = 3; i < img.data.length; i += 4) if (img.data[i] < 128) return true;
    return false;
  }

  // ------------------------------------------------------------------------------------------
  // the scene: background, the figure at its placement, a dashed box around it
  function figureCorners() {
    const f = state.figure, t = -state.angle * Math.PI / 180, s = state.scale;
    const c = Math.cos(t) * s, n = Math.sin(t) * s, hw = f.width / 2, hh = f.height / 2;
    return [[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]].map(([u, v]) =>
      [state.x + c * u - n * v, state.y + n * u + c * v]);
  }
  function drawScene() {
    const bg = state.background;
    if (!bg) return;
    if (scene.width !== bg.width || scene.height !== bg.height) {
      scene.width = bg.width;
      scene.height = bg.height;
    }
    sctx.setTransform(1, 0, 0, 1, 0, 0);
    sctx.drawImage(bg.bitmap, 0, 0);
    const f = state.figure;
    if (!f) return;
    // Placement angles turn counter-clockwise on screen (y down), the canvas' clockwise: negate.
    sctx.save();
    sctx.translate(state.x, state.y);
    sctx.rotate(-state.angle * Math.PI / 180);
    sctx.scale(state.scale, state.scale);
    sctx.drawImage(f.bitmap, -f.width / 2, -f.height / 2);
    sctx.restore();
    const lw = Math.max(1, bg.width / 500);
    sctx.lineWidth = lw;
    sctx.setLineDash([4 * lw, 3 * lw]);
    sctx.strokeStyle = 'rgba(255, 220, 0, 0.9)';
    sctx.beginPath();
    figureCorners().forEach(([px, py], i) => (i ? sctx.lineTo(px, py) : sctx.moveTo(px, py)));
    sctx.closePath();
    sctx.stroke();
    sctx.setLineDash([]);
  }

  // pointer position in background pixels
  function toImage(ev) {
    const r = scene.getBoundingClientRect();
    return { x: (ev.clientX - r.left) * scene.width / r.width, y: (ev.clientY - r.top) * scene.height / r.height };
  }
  function hitsFigure(p) {
    if (!state.figure) return false;
    const t = state.angle * Math.PI / 180, dx = p.x - state.x, dy = p.y - state.y;
    const u = (Math.cos(t) * dx - Math.sin(t) * dy) / state.scale, v = (Math.sin(t) * dx + Math.cos(t) * dy) / state.scale;
    return Math.abs(u) <= state.figure.width / 2 && Math.abs(v) <= state.figure.height / 2;
  }
  function clampPosition() {
    if (!state.background) return;
    state.x = Math.min(Math.max(state.x, 0), state.background.width);
    state.y = Math.min(Math.max(state.y, 0), state.background.height);
  }
  let drag = null;
  scene.addEventListener('pointerdown', (ev) => {
    if (!state.figure || ev.button !== 0) return;
    const p = toImage(ev);
    // On the figure: grab it where it was touched. Elsewhere: the figure's centre jumps there.
    drag = hitsFigure(p) ? { dx: state.x - p.x, dy: state.y - p.y } : { dx: 0, dy: 0 };
    scene.setPointerCapture(ev.pointerId);
    scene.classList.add('dragging');
    state.x = p.x + drag.dx;
    state.y = p.y + drag.dy;
    clampPosition();
    drawScene();
    ev.preventDefault();
  });
  scene.addEventListener('pointermove', (ev) => {
    if (!drag) return;
    const p = toImage(ev);
    state.x = p.x + drag.dx;
    state.y = p.y + drag.dy;
    clampPosition();
    drawScene();
  });
  const endDrag = () => { drag = null; scene.classList.remove('dragging'); };
  scene.addEventListener('pointerup', endDrag);
  scene.addEventListener('pointercancel', endDrag);
  scene.addEventListener('keydown', (ev) => {
    const step = ev.shiftKey ? 10 : 1;
    const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (!moves[ev.key]) return;
    state.x += moves[ev.key][0];
    state.y += moves[ev.key][1];
    clampPosition();
    drawScene();
    ev.preventDefault();
  });

  // ------------------------------------------------------------------------------------------
  // sliders and inputs
  function bindRange(id, key, show) {
    const input = $(id), out = $(id + '-out');
    const apply = () => {
      state[key] = Number(input.value);
      out.textContent = show(state[key]);
      drawScene();
    };
    input.addEventListener('input', apply);
    return (v) => { input.value = String(v); apply(); };
  }
  const setAngle = bindRange('angle', 'angle', (v) => `${v}\u00b0`);
  const setScale = bindRange('scale', 'scale', (v) => v.toFixed(2));
  const setDifficulty = bindRange('difficulty', 'difficulty', (v) => DIFFICULTIES[v]);
  $('seed').addEventListener('input', () => {
    const v = Math.floor(Number($('seed').value));
    state.seed = Number.isFinite(v) && v >= 0 ? v : 1;
  });

  async function loadBackground(source) {
    const img = await decode(source, MAX_BACKGROUND_SIDE);
    state.background = img;
    clampPosition();
    drawScene();
    return img.note;
  }
  async function loadFigure(source, placeDefault) {
    const img = await decode(source, MAX_FIGURE_SIDE);
    if (!hasTransparency(img))
      throw new Error('the figure has no transparent pixels: its alpha channel is the mask of what to ' +
                      'hide, so use a PNG or WebP with the figure cut out');
    state.figure = img;
    if (placeDefault && state.background) {  // centre it at about a third of the background
      const bg = state.background;
      const k = Math.min(2, Math.max(0.1, Math.min(bg.width / 3 / img.width, bg.height / 3 / img.height)));
      state.x = bg.width / 2;
      state.y = bg.height / 2;
      setScale(Math.round(k * 100) / 100);
    }
    drawScene();
    return img.note;
  }
  async function useFile(kind, file) {
    if (!file) return;
    try {
      setStatus(`Reading ${file.name}\u2026`);
      const note = kind === 'background' ? await loadBackground(file) : await loadFigure(file, true);
      setStatus(`${kind === 'background' ? 'Background' : 'Figure'}: ${file.name}${note}. ` +
                'Place the figure, then press Generate.');
    } catch (e) {
      setStatus(`${file.name}: ${e.message || e}`, true);
    }
    updateButtons();
  }
  $('bg-file').addEventListener('change', (ev) => useFile('background', ev.target.files[0]));
  $('fig-file').addEventListener('change', (ev) => useFile('figure', ev.target.files[0]));
  // Drops: on a zone, that kind; on the scene, a figure if the image has transparency.
  function dropTarget(el, kind) {
    el.addEventListener('dragover', (ev) => { ev.preventDefault(); el.classList.add('dropping'); });
    el.addEventListener('dragleave', () => el.classList.remove('dropping'));
    el.addEventListener('drop', async (ev) => {
      ev.preventDefault();
      el.classList.remove('dropping');
      const file = ev.dataTransfer.files[0];
      if (!file) return;
      let k = kind;
      if (!k) {
        try { k = hasTransparency(await decode(file, MAX_FIGURE_SIDE)) ? 'figure' : 'background'; }
        catch (e) { setStatus(`${file.name}: ${e.message || e}`, true); return; }
      }
      useFile(k, file);
    });
  }
  dropTarget($('bg-drop'), 'background');
  dropTarget($('fig-drop'), 'figure');
  dropTarget(scene, null);

  async function loadSample() {
    await loadBackground(SAMPLE.background);
    await loadFigure(SAMPLE.figure, false);
    state.x = SAMPLE.x;
    state.y = SAMPLE.y;
    setAngle(SAMPLE.angle);
    setScale(SAMPLE.scale);
    drawScene();
  }
  $('reset').addEventListener('click', async () => {
    try { await loadSample(); setStatus('The bundled sample: place the figure, then press Generate.'); }
    catch (e) { setStatus(`cannot load the bundled sample: ${e.message || e}`, true); }
    updateButtons();
  });

  // ------------------------------------------------------------------------------------------
  // the worker
  let worker = null;
  let readyResolve;
  const workerReady = new Promise((r) => { readyResolve = r; });
  function startWorker() {
    worker = new Worker('worker.js', { type: 'module' });
    worker.onmessage = (ev) => onWorkerMessage(ev.data);
    worker.onerror = (ev) => {
      setStatus(`worker error: ${ev.message || 'cannot start the worker'}`, true);
      state.busy = false;
      updateButtons();
    };
  }
  function showResult() {
    const r = state.result;
    if (!r) return;
    if (resultCanvas.width !== r.width || resultCanvas.height !== r.height) {
      resultCanvas.width = r.width;
      resultCanvas.height = r.height;
    }
    const px = state.revealed ? r.overlay : r.image;
    const shown = new Uint8ClampedArray(px);  // (a copy: the found figures' outlines go on it)
    const g = state.game;
    if (g && r.mode === 'play') {
      const w = r.width, h = r.height, k = r.key;
      for (let y = 0; y < h; ++y)
        for (let x = 0; x < w; ++x) {
          const id = k[y * w + x];
          if (!id || !g.found[id - 1]) continue;
          const edge = x === 0 || y === 0 || x === w - 1 || y === h - 1 || k[y * w + x - 1] !== id ||
                       k[y * w + x + 1] !== id || k[(y - 1) * w + x] !== id || k[(y + 1) * w + x] !== id;
          if (edge) shown.set([255, 230, 0, 255], 4 * (y * w + x));
        }
    }
    rctx.putImageData(new ImageData(shown, r.width, r.height), 0, 0);
  }

  // ------------------------------------------------------------------------------------------
  // Play mode: the game's line, clicks on the result, hints
  function gameLine() {
    const g = state.game;
    if (!g) { $('game').textContent = ''; return; }
    const found = g.found.filter((f) => f).length;
    const secs = ((g.solvedMs || performance.now()) - g.startMs) / 1000;
    $('game').textContent = found === g.count
      ? `Solved: ${g.count} of ${g.count} found in ${secs.toFixed(0)} s, ${g.misses} misses, ${g.hints} hints.`
      : `${found} of ${g.count} found, ${g.misses} misses, ${g.hints} hints, ${DIFFICULTIES[g.difficulty]}, ${secs.toFixed(0)} s`;
  }
  setInterval(() => { if (state.game && !state.game.solvedMs) gameLine(); }, 500);
  resultCanvas.addEventListener('pointerdown', (ev) => {
    const g = state.game, r = state.result;
    if (!g || !r || r.mode !== 'play' || state.busy || g.solvedMs || ev.button !== 0) return;
    const b = resultCanvas.getBoundingClientRect();
    const x = Math.floor((ev.clientX - b.left) * r.width / b.width), y = Math.floor((ev.clientY - b.top) * r.height / b.height);
    if (x < 0 || y < 0 || x >= r.width || y >= r.height) return;
    const id = r.key[y * r.width + x];
    if (id > 0 && !g.found[id - 1]) {
      g.found[id - 1] = true;
      if (g.found.every((f) => f)) g.solvedMs = performance.now();
    } else if (id === 0) {
      g.misses += 1;
    }
    showResult();
    gameLine();
    updateButtons();
  });
  // a run in the worker: the page busy, its progress and status reset; the images move over
  const copyImage = (img) => ({ width: img.width, height: img.height, data: img.data.slice() });
  function startRun(msg) {
    state.busy = true;
    state.runId += 1;
    app.progress = [];
    app.lastError = null;
    $('progress').value = 0;
    setStatus('Starting\u2026');
    updateButtons();
    msg.id = state.runId;
    worker.postMessage(msg, msg.background ? [msg.background.data.buffer, msg.figure.data.buffer] : []);
  }
  $('play').addEventListener('click', () => {
    if (!state.background || !state.figure || state.busy) return;
    const count = Math.min(4, Math.max(1, Math.floor(Number($('count').value)) || 2));
    state.game = { count, found: [], misses: 0, hints: 0, difficulty: 2, startMs: 0, solvedMs: 0, pending: true };
    startRun({ type: 'play', background: copyImage(state.background), figure: copyImage(state.figure), count,
                   scale: state.scale, seed: state.seed });
  });
  $('hint').addEventListener('click', () => {
    const g = state.game;
    if (!g || state.busy || g.difficulty === 0 || g.found.every((f) => f)) return;
    g.hints += 1;
    startRun({ type: 'hint', difficulty: g.difficulty - 1 });
  });
  function onWorkerMessage(m) {
    if (m.type === 'ready') {
      state.workerReady = true;
      app.timings.wasmReadyMs = m.ms;
      readyResolve();
      updateButtons();
      return;
    }
    if (m.type === 'warm') {
      app.timings.warmupMs = m.ms;
      return;
    }
    if (m.id !== undefined && m.id !== state.runId && m.id !== -1) return;  // a stale run
    if (m.type === 'progress') {
      app.progress.push({ stage: m.stage, fraction: m.fraction });
      $('progress').value = m.fraction;
      setStatus(`${m.stage} ${Math.round(m.fraction * 100)}%`);
    } else if (m.type === 'result') {
      state.busy = false;
      state.result = m;
      state.revealed = false;
      if (m.mode === 'play') {
        const g = state.game;
        g.difficulty = m.difficulty;
        if (g.pending) {  // a new game: as many figures as were placed
          g.count = m.centres.length;
          g.found = new Array(g.count).fill(false);
          g.startMs = performance.now();
          g.pending = false;
        }
      } else {
        state.game = null;
      }
      app.lastResult = { width: m.width, height: m.height, hash: m.hash, ms: m.ms, report: m.report,
                         mode: m.mode || 'generate', difficulty: m.difficulty, centres: m.centres,
                         sinceLoadMs: performance.now() - tStart };
      $('progress').value = 1;
      showResult();
      resultCanvas.toBlob((b) => {
        const a = $('download');
        if (a.href.startsWith('blob:')) URL.revokeObjectURL(a.href);
        a.href = URL.createObjectURL(b);
        a.setAttribute('aria-disabled', 'false');
      }, 'image/png');
      setStatus(m.mode === 'play'
        ? `Done in ${(m.ms / 1000).toFixed(2)} s: ${state.game.count} figures hidden (${DIFFICULTIES[m.difficulty]}). Click where you see one.`
        : `Done in ${(m.ms / 1000).toFixed(2)} s (${m.width}x${m.height}). Can you find the figure?`);
      gameLine();
      updateButtons();
    } else if (m.type === 'error') {
      state.busy = false;
      if (state.game && state.game.pending) state.game = null;
      $('progress').value = 0;
      setStatus(`camo: ${m.message}`, true);
      updateButtons();
    }
  }

  $('generate').addEventListener('click', () => {
    if (!state.background || !state.figure || state.busy) return;
    startRun({ type: 'generate', background: copyImage(state.background), figure: copyImage(state.figure),
               x: state.x, y: state.y, angle: state.angle, scale: state.scale,
               difficulty: state.difficulty, seed: state.seed });
  });
  $('reveal').addEventListener('click', () => {
    if (!state.result) return;
    state.revealed = !state.revealed;
    showResult();
    updateButtons();
  });

  // ------------------------------------------------------------------------------------------
  startWorker();
  app.ready = Promise.all([workerReady, loadSample()]).then(() => {
    app.timings.readyMs = performance.now() - tStart;
    setStatus('Drag the figure to place it, set rotation, scale and difficulty, then press Generate.');
    updateButtons();
  }, (e) => {
    setStatus(`cannot load the bundled sample: ${e.message || e}`, true);
    throw e;
  });
})();
