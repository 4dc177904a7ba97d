// End-to-end test of the browser demo, run by tools/test_web.sh:
//   node examples/web/e2e_test.js SITE_DIR OUT_DIR
// Serves SITE_DIR on 127.0.0.1 (a free port), drives Debian's chromium headless through
// playwright-core (NODE_PATH must find it), and checks: the page loads without errors, the
// figure can be dragged, rotated and scaled, Generate produces an image of the background's
// size that differs from the background inside the figure (and nowhere else), progress arrives
// from the worker, and "Reveal answer" shows the overlay; then a round of the Play mode: two
// copies hidden, a miss, a hit (its outline shown), a hint (one difficulty easier, a new image),
// the last hit solves it. Writes OUT_DIR/screenshot.png (answer
// shown), OUT_DIR/result.png, OUT_DIR/browser_bg.rgba, OUT_DIR/browser_fig.rgba and prints
// `e2e: {...}` (JSON: times, hash, placement) for the shell to compare with a native run.
'use strict';

const http = require('http');
const fs = require('fs');
const path = require('path');
const { chromium } = require('playwright-core');

const [siteDir, outDir] = process.argv.slice(2);
if (!siteDir || !outDir) {
  console.error('usage: node e2e_test.js SITE_DIR OUT_DIR');
  process.exit(2);
}
const CHROMIUM = process.env.CAMO_CHROMIUM || '/usr/bin/chromium';
const TIMEOUT_MS = Number(process.env.CAMO_E2E_TIMEOUT_MS || 180000);

const failures = [];
function check(cond, what) {
  console.log(`e2e: ${cond ? 'ok  ' : 'FAIL'} ${what}`);
  if (!cond) failures.push(what);
}

const TYPES = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
                '.mjs': 'text/javascript; charset=utf-8',
                '.wasm': 'application/wasm', '.png': 'image/png', '.css': 'text/css' };
function serve(root) {
  const server = http.createServer((req, res) => {
    const url = new URL(req.url, 'http://localhost');
    let rel = decodeURIComponent(url.pathname);
    if (rel.endsWith('/')) rel += 'index.html';
    const file = path.join(root, path.normalize(rel).replace(/^([/\\])+/, ''));
    if (!file.startsWith(path.resolve(root))) { res.writeHead(403); res.end(); return; }
    fs.readFile(file, (err, data) => {
      if (err) { res.writeHead(404); res.end('not found'); return; }
      res.writeHead(200, { 'Content-Type': TYPES[path.extname(file)] || 'application/octet-stream',
                           'Cache-Control': 'no-store' });
      res.end(data);
    });
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

async function main() {
  fs.mkdirSync(outDir, { recursive: true });
  const server = await serve(path.resolve(siteDir));
  const url = `http://127.0.0.1:${server.address().port}/index.html`;
  const browser = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync'],
  });
  let summary = {};
  try {
    const page = await browser.newPage({ viewport: { width: 1200, height: 900 } });
    const problems = [];
    page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
    page.on('console', (m) => {
      if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
    });
    page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()}`));

    const t0 = Date.now();
    await page.goto(url);
    await page.waitForFunction(() => window.camoApp && window.camoApp.ready, null, { timeout: TIMEOUT_MS });
    await page.evaluate(() => window.camoApp.ready);
    const tReady = Date.now();
    const info = await page.evaluate(() => ({
      bg: [camoApp.state.background.width, camoApp.state.background.height],
      fig: [camoApp.state.figure.width, camoApp.state.figure.height],
      at: [camoApp.state.x, camoApp.state.y], timings: camoApp.timings,
    }));
    check(info.bg[0] === 512 && info.bg[1] === 375, `bundled background decoded (${info.bg.join('x')})`);
    check(info.fig[0] === 225 && info.fig[1] === 150, `bundled figure decoded (${info.fig.join('x')})`);
    check(await page.isEnabled('#generate'), 'Generate is enabled once the worker is ready');

    // Drag the figure from its centre to (440, 165) in background pixels (the right cliff).
    const box = await page.locator('#scene').boundingBox();
    const toClient = (x, y) => [box.x + x * box.width / info.bg[0], box.y + y * box.height / info.bg[1]];
    const [sx, sy] = toClient(info.at[0] + 10, info.at[1] + 5);  // grab off-centre
    const target = [440, 165];
    const [ex, ey] = toClient(target[0] + 10, target[1] + 5);
    await page.mouse.move(sx, sy);
    await page.mouse.down();
    await page.mouse.move(ex, ey, { steps: 12 });
    await page.mouse.up();
    const at = await page.evaluate(() => [camoApp.state.x, camoApp.state.y]);
    const tol = 1.5 * info.bg[0] / box.width;
    check(Math.abs(at[0] - target[0]) < tol && Math.abs(at[1] - target[1]) < tol,
          `drag moved the figure centre to (${at[0].toFixed(2)}, ${at[1].toFixed(2)}), wanted (${target.join(', ')})`);

    // Rotation, scale, difficulty through the sliders' input events.
    const setRange = (sel, v) => page.$eval(sel, (el, val) => {
      el.value = String(val);
      el.dispatchEvent(new Event('input', { bubbles: true }));
    }, v);
    await setRange('#angle', 12);
    await setRange('#scale', 0.5);
    await setRange('#difficulty', 2);
    const st = await page.evaluate(() => ({ angle: camoApp.state.angle, scale: camoApp.state.scale,
                                            difficulty: camoApp.state.difficulty, seed: camoApp.state.seed }));
    check(st.angle === 12 && st.scale === 0.5 && st.difficulty === 2,
          `sliders set angle ${st.angle}, scale ${st.scale}, difficulty ${st.difficulty}`);
    check((await page.textContent('#difficulty-out')) === 'hard', 'difficulty label reads "hard"');
    await page.screenshot({ path: path.join(outDir, 'screenshot_scene.png') });

    // Generate and wait for the result.
    const tGen = Date.now();
    await page.click('#generate');
    await page.waitForFunction(() => camoApp.lastResult || camoApp.lastError, null, { timeout: TIMEOUT_MS });
    const tDone = Date.now();
    const err = await page.evaluate(() => camoApp.lastError);
    check(!err, `generate finished without error${err ? ': ' + err : ''}`);
    const res = await page.evaluate(() => camoApp.lastResult);
    if (!res) throw new Error('no result');
    check(res.width === info.bg[0] && res.height === info.bg[1], `result has the background's size (${res.width}x${res.height})`);
    const prog = await page.evaluate(() => camoApp.progress);
    const stages = [...new Set(prog.map((p) => p.stage))];
    check(prog.length >= 3 && stages.includes('synthesis'), `progress from the worker: ${prog.length} messages, stages ${stages.join(' ')}`);

    // Pixels: the result against the background, inside and outside the answer key.
    const px = await page.evaluate(() => {
      const r = camoApp.state.result, bg = camoApp.state.background.data;
      const c = document.getElementById('result');
      const shown = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let inside = 0, outside = 0, diffIn = 0, changedIn = 0, changedOut = 0, shownSame = 0;
      for (let i = 0; i < r.width * r.height; ++i) {
        let d = 0;
        for (let k = 0; k < 3; ++k) d += Math.abs(r.image[4 * i + k] - bg[4 * i + k]);
        if (r.key[i]) { ++inside; diffIn += d; if (d) ++changedIn; } else { ++outside; if (d) ++changedOut; }
        if (shown[4 * i] === r.image[4 * i] && shown[4 * i + 1] === r.image[4 * i + 1] && shown[4 * i + 2] === r.image[4 * i + 2]) ++shownSame;
      }
      return { inside, outside, meanDiffIn: inside ? diffIn / inside / 3 : 0, changedIn, changedOut, shownSame,
               total: r.width * r.height };
    });
    const area = 225 * 150 * 0.25;  // bounding box of the figure at scale 0.5 (mask is a part)
    check(px.inside > 0.2 * area && px.inside < area, `answer key covers ${px.inside} pixels (figure box ${area})`);
    check(px.changedIn > 0.5 * px.inside && px.meanDiffIn > 3,
          `result differs from the background inside the figure (${px.changedIn}/${px.inside} pixels, mean |diff| ${px.meanDiffIn.toFixed(1)})`);
    check(px.changedOut === 0, `result equals the background outside the figure (${px.changedOut} pixels differ)`);
    check(px.shownSame === px.total, 'the result canvas shows the result');
    fs.writeFileSync(path.join(outDir, 'result.png'),
                     Buffer.from((await page.$eval('#result', (c) => c.toDataURL('image/png'))).split(',')[1], 'base64'));

    // Reveal answer: the canvas switches to the overlay (dimmed outside the figure), and back.
    await page.click('#reveal');
    const rev = await page.evaluate(() => {
      const r = camoApp.state.result, c = document.getElementById('result');
      const shown = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let same = 0, dimmed = 0, n = 0;
      for (let i = 0; i < r.width * r.height; ++i) {
        if (shown[4 * i] === r.overlay[4 * i] && shown[4 * i + 1] === r.overlay[4 * i + 1]) ++same;
        if (!r.key[i]) { ++n; if (shown[4 * i] <= r.image[4 * i] * 0.4 + 1) ++dimmed; }
      }
      return { same, dimmed, n, total: r.width * r.height,
               pressed: document.getElementById('reveal').getAttribute('aria-pressed') };
    });
    check(rev.same === rev.total && rev.pressed === 'true', 'Reveal answer shows the answer overlay');
    check(rev.dimmed > 0.95 * rev.n, `overlay dims the background (${rev.dimmed}/${rev.n})`);
    await page.screenshot({ path: path.join(outDir, 'screenshot.png') });
    await page.click('#reveal');
    const back = await page.evaluate(() => document.getElementById('reveal').getAttribute('aria-pressed'));
    check(back === 'false', 'Reveal answer toggles back');

    // The browser's decoded inputs, for the native cross-check of the hash.
    const raw = await page.evaluate(() => {
      const b64 = (u8) => {
        let s = '';
        for (let i = 0; i < u8.length; i += 0x8000) s += String.fromCharCode.apply(null, u8.subarray(i, i + 0x8000));
        return btoa(s);
      };
      const s = camoApp.state;
      return { bg: b64(s.background.data), fig: b64(s.figure.data) };
    });
    fs.writeFileSync(path.join(outDir, 'browser_bg.rgba'), Buffer.from(raw.bg, 'base64'));
    fs.writeFileSync(path.join(outDir, 'browser_fig.rgba'), Buffer.from(raw.fig, 'base64'));

    // Play mode: two copies hidden where they hide best, hard first; a miss, a hit, a hint (one
    // difficulty easier, a new image, the found figure stays found), the last hit: solved.
    const waitRun = async (prevHash) => {
      await page.waitForFunction((h) => (camoApp.lastResult && camoApp.lastResult.mode === 'play' &&
                                         camoApp.lastResult.hash !== h && !camoApp.state.busy) || camoApp.lastError,
                                 prevHash, { timeout: TIMEOUT_MS });
      const e = await page.evaluate(() => camoApp.lastError);
      check(!e, `play run finished without error${e ? ': ' + e : ''}`);
      return page.evaluate(() => camoApp.lastResult);
    };
    const tPlay = Date.now();
    await page.click('#play');
    const p1 = await waitRun(res.hash);
    const tPlayed = Date.now();
    const game = await page.evaluate(() => ({ count: camoApp.state.game.count, difficulty: camoApp.state.game.difficulty }));
    check(game.count === 2 && p1.centres.length === 2 && game.difficulty === 2, `Play hid ${game.count} figures at ${game.difficulty}`);
    const clickAt = async (x, y) => {
      const b = await page.locator('#result').boundingBox();
      await page.mouse.click(b.x + (x + 0.5) * b.width / p1.width, b.y + (y + 0.5) * b.height / p1.height);
    };
    const spots = await page.evaluate(() => {
      const r = camoApp.state.result, w = r.width, h = r.height, k = r.key;
      let miss = null;
      for (let y = 12; y + 12 < h && !miss; y += 7)
        for (let x = 12; x + 12 < w && !miss; x += 7) {
          let clear = true;
          for (let v = -12; v <= 12 && clear; ++v) for (let u = -12; u <= 12 && clear; ++u) clear = k[(y + v) * w + x + u] === 0;
          if (clear) miss = [x, y];
        }
      const centres = [];
      for (let id = 1; id <= camoApp.state.game.count; ++id) {
        let sx = 0, sy = 0, n = 0;
        for (let i = 0; i < w * h; ++i) if (k[i] === id) { sx += i % w; sy += (i / w) | 0; ++n; }
        let best = null, bd = Infinity;
        for (let i = 0; i < w * h; ++i) {
          if (k[i] !== id) continue;
          const d = (i % w - sx / n) ** 2 + (((i / w) | 0) - sy / n) ** 2;
          if (d < bd) { bd = d; best = [i % w, (i / w) | 0]; }
        }
        centres.push(best);
      }
      return { miss, centres };
    });
    await clickAt(spots.miss[0], spots.miss[1]);
    let g = await page.evaluate(() => ({ misses: camoApp.state.game.misses, found: camoApp.state.game.found.slice() }));
    check(g.misses === 1 && !g.found.includes(true), `a click on the background (${spots.miss.join(', ')}) is a miss`);
    await clickAt(spots.centres[0][0], spots.centres[0][1]);
    g = await page.evaluate(() => ({ misses: camoApp.state.game.misses, found: camoApp.state.game.found.slice() }));
    check(g.found[0] && !g.found[1] && g.misses === 1, `a click on figure 1's centre (${spots.centres[0].join(', ')}) is a hit`);
    const outlined = await page.evaluate(() => {
      const r = camoApp.state.result, w = r.width, k = r.key, c = document.getElementById('result');
      const shown = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let edge = 0, yellow = 0;
      for (let i = w; i < k.length - w; ++i) {
        if (k[i] !== 1 || (k[i - 1] === 1 && k[i + 1] === 1 && k[i - w] === 1 && k[i + w] === 1)) continue;
        ++edge;
        if (shown[4 * i] === 255 && shown[4 * i + 1] === 230 && shown[4 * i + 2] === 0) ++yellow;
      }
      return { edge, yellow };
    });
    check(outlined.edge > 50 && outlined.yellow === outlined.edge, `the found figure's outline is shown (${outlined.yellow}/${outlined.edge} pixels)`);
    await page.click('#hint');
    const p2 = await waitRun(p1.hash);
    g = await page.evaluate(() => ({ difficulty: camoApp.state.game.difficulty, hints: camoApp.state.game.hints,
                                     found: camoApp.state.game.found.slice() }));
    check(g.difficulty === 1 && g.hints === 1 && g.found[0] && p2.hash !== p1.hash,
          `the hint re-ran one difficulty easier (${g.difficulty}) with a new image, figure 1 still found`);
    await clickAt(spots.centres[1][0], spots.centres[1][1]);
    const solved = await page.evaluate(() => ({ found: camoApp.state.game.found.slice(), line: document.getElementById('game').textContent,
                                                hintDisabled: document.getElementById('hint').disabled }));
    check(solved.found.every((f) => f) && solved.line.startsWith('Solved') && solved.hintDisabled,
          `the last hit solves the round: "${solved.line}"`);
    await page.screenshot({ path: path.join(outDir, 'screenshot_play.png') });

    check(problems.length === 0, `no page errors${problems.length ? ': ' + problems.join('; ') : ''}`);
    summary = {
      page_ready_ms: tReady - t0, wasm_ready_ms: Math.round(info.timings.wasmReadyMs),
      generate_ms: tDone - tGen, worker_run_ms: Math.round(res.ms),
      first_image_ms: tDone - t0 - (tGen - tReady),  // load + generate, without the scripted UI steps
      hash: res.hash, x: at[0], y: at[1], angle: st.angle, scale: st.scale,
      difficulty: ['easy', 'medium', 'hard'][st.difficulty], seed: st.seed,
      bg: info.bg, fig: info.fig, play_ms: tPlayed - tPlay,
    };
  } finally {
    await browser.close();
    server.close();
  }
  console.log('e2e: ' + JSON.stringify(summary));
  if (failures.length) {
    console.log(`e2e: ${failures.length} check(s) failed`);
    process.exit(1);
  }
}

main().catch((e) => {
  console.error('e2e: FAILED:', e && e.stack ? e.stack : e);
  process.exit(1);
});
