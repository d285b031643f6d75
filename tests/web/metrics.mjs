// Reports the browser demo's sizes and start-up time (issue 5):
//   wasm after wasm-opt, raw / gzip -9 / brotli -11 (target: compressed <= 2 MB), and
//   navigation-to-first-frame in headless chromium (target: <= 2 s), median of QUADSIM_RUNS (5).
// Run after scripts/build-web.sh:  node tests/web/metrics.mjs   (or scripts/web-metrics.sh)
// Exits 1 if a target is missed.  First frame = window.__quadsim_first_frame_ms, i.e.
// performance.now() (ms since navigation start) when the app published its first frame.

import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';
import { siteDir, startStaticServer, launchBrowser, openPage } from './harness.mjs';

const runs = Number(process.env.QUADSIM_RUNS ?? 5);
const wasmPath = path.join(siteDir, 'quadsim_bg.wasm');
const raw = fs.readFileSync(wasmPath);
const gzip = zlib.gzipSync(raw, { level: 9 }).length;
const brotli = zlib.brotliCompressSync(raw, { params: { [zlib.constants.BROTLI_PARAM_QUALITY]: 11 } }).length;
const js = fs.statSync(path.join(siteDir, 'quadsim.js')).size;
const mb = (n) => `${(n / 1e6).toFixed(2)} MB`;

const server = await startStaticServer();
const browser = await launchBrowser();
const times = [];
try {
  for (const query of Array.from({ length: runs }, () => '?webgl')) {
    const page = await openPage(browser.context, server.url + query);
    const handle = await page.waitForFunction(() => window.__quadsim_first_frame_ms, null, { timeout: 60_000 });
    times.push(await handle.jsonValue());
    if (page.problems.length) console.log('page problems:', page.problems);
    await page.close();
  }
} finally {
  await browser.close();
  await server.close();
}
times.sort((a, b) => a - b);
const median = times[Math.floor(times.length / 2)];
const sizeOk = Math.min(gzip, brotli) <= 2e6 && brotli <= 2e6;
const timeOk = median <= 2000;
console.log(`wasm (after wasm-opt): ${mb(raw.length)} raw, ${mb(gzip)} gzip -9, ${mb(brotli)} brotli -11 ` +
  `(target <= 2 MB compressed: ${sizeOk ? 'met' : 'MISSED'}); glue quadsim.js ${(js / 1e3).toFixed(1)} kB`);
console.log(`navigation to first frame (headless chromium, WebGL2/SwiftShader, ${runs} loads): ` +
  `median ${median.toFixed(0)} ms, min ${times[0].toFixed(0)} ms, max ${times[times.length - 1].toFixed(0)} ms ` +
  `(target <= 2000 ms: ${timeOk ? 'met' : 'MISSED'})`);
process.exit(sizeOk && timeOk ? 0 : 1);
