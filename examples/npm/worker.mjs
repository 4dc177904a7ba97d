// camo-wasm's Worker: runs generate() off the caller's thread. Loaded by createWorker() (camo.mjs's
// sibling worker_client.mjs) as a module Worker in browsers, or as a node:worker_threads Worker.
// Messages in: {id, options} (options as generate()'s, without onProgress). Out: {id, progress:
// [stage, fraction]}, {id, result}, {id, error}.
// SPDX-License-Identifier: MIT
import { generate } from './camo.mjs';

const port = typeof self !== 'undefined' && typeof self.postMessage === 'function'
  ? { post: (m, t) => self.postMessage(m, t), on: (f) => { self.onmessage = (e) => f(e.data); } }
  : await (async () => {
    const { parentPort } = await import('node:worker_threads');
    return { post: (m, t) => parentPort.postMessage(m, t), on: (f) => parentPort.on('message', f) };
  })();

port.on(async ({ id, options }) => {
  try {
    const result = await generate({ ...options, onProgress: (stage, fraction) => { port.post({ id, progress: [stage, fraction] }); return true; } });
    port.post({ id, result }, [result.image.data.buffer, result.overlay.data.buffer, result.answerKey.data.buffer]);
  } catch (e) {
    port.post({ id, error: String(e && e.message ? e.message : e) });
  }
});
