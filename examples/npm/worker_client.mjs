// camo-wasm's Worker wrapper: the same generate() on a Worker, so a page (or a node program)
// keeps its thread while the image is made.
//
//   import { createWorker } from 'camo-wasm/worker';
//   const w = await createWorker();
//   const result = await w.generate({ background, figures, difficulty, seed, onProgress });
//   w.terminate();
//
// In a browser it starts a module Worker, under node a node:worker_threads Worker. onProgress is
// called with (stage, fraction) as the worker reports them (it cannot cancel: terminate() does).
// SPDX-License-Identifier: MIT
export async function createWorker() {
  const url = new URL('./worker.mjs', import.meta.url);
  let worker, on;
  if (typeof Worker === 'function') {
    worker = new Worker(url, { type: 'module' });
    on = (f) => { worker.onmessage = (e) => f(e.data); worker.onerror = (e) => f({ id: -1, error: String(e.message || e) }); };
  } else {
    const wt = await import('node:worker_threads');
    worker = new wt.Worker(url);
    on = (f) => { worker.on('message', f); worker.on('error', (e) => f({ id: -1, error: String(e.message || e) })); };
  }
  const pending = new Map();
  let next = 1;
  on((m) => {
    if (m.id === -1) {  // the worker itself failed: every call fails
      for (const p of pending.values()) p.reject(new Error(m.error));
      pending.clear();
      return;
    }
    const p = pending.get(m.id);
    if (!p) return;
    if (m.progress) {
      if (p.onProgress) p.onProgress(m.progress[0], m.progress[1]);
    } else if (m.error !== undefined) {
      pending.delete(m.id);
      p.reject(new Error(m.error));
    } else {
      pending.delete(m.id);
      p.resolve(m.result);
    }
  });
  return {
    generate(options) {
      const { onProgress, ...rest } = options || {};
      const id = next++;
      return new Promise((resolve, reject) => {
        pending.set(id, { resolve, reject, onProgress });
        worker.postMessage({ id, options: rest });
      });
    },
    terminate() {
      for (const p of pending.values()) p.reject(new Error('the worker was terminated'));
      pending.clear();
      return worker.terminate();
    },
  };
}
