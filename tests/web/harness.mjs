// Shared helpers for the browser tests and the metrics script: a static server for dist/web on
// 127.0.0.1, Debian's chromium through playwright-core, and waiting on `window.__quadsim`
// (the contract is documented at the top of web.test.mjs and in src/web_state.rs).

import http from 'node:http';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repoRoot = path.resolve(here, '..', '..');
export const siteDir = path.resolve(process.env.QUADSIM_SITE_DIR ?? path.join(repoRoot, 'dist', 'web'));
export const chromiumPath = process.env.CHROMIUM ?? '/usr/bin/chromium';

const mimeTypes = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.wasm': 'application/wasm',
  '.css': 'text/css; charset=utf-8',
  '.json': 'application/json',
  '.png': 'image/png',
  '.svg': 'image/svg+xml',
  '.ico': 'image/x-icon',
};

/** Serves `dir` on 127.0.0.1 at a free port. Resolves to { url, close }. */
export async function startStaticServer(dir = siteDir) {
  if (!fs.existsSync(path.join(dir, 'index.html'))) {
    throw new Error(`${dir}/index.html is missing: build the site first with scripts/build-web.sh`);
  }
  const root = fs.realpathSync(dir);
  const server = http.createServer((req, res) => {
    let pathname;
    try {
      pathname = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    } catch {
      res.writeHead(400).end('bad request');
      return;
    }
    if (pathname.endsWith('/')) pathname += 'index.html';
    const file = path.resolve(root, '.' + pathname);
    if (!file.startsWith(root + path.sep) || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
      res.writeHead(404, { 'content-type': 'text/plain' }).end('not found');
      return;
    }
    res.writeHead(200, {
      'content-type': mimeTypes[path.extname(file)] ?? 'application/octet-stream',
      'cache-control': 'no-store',
    });
    fs.createReadStream(file).pipe(res);
  });
  await new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(0, '127.0.0.1', resolve);
  });
  const { port } = server.address();
  return {
    url: `http://127.0.0.1:${port}/`,
    close: () => new Promise((resolve) => { server.closeAllConnections?.(); server.close(() => resolve()); }),
  };
}

/** Launches headless Debian chromium with the flags that work on this kind of machine. */
export async function launchBrowser() {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'quadsim-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: chromiumPath,
    headless: true,
    viewport: { width: 800, height: 520 },
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--enable-unsafe-swiftshader',
    ],
  });
  return {
    context,
    close: async () => {
      await context.close();
      fs.rmSync(userDataDir, { recursive: true, force: true });
    },
  };
}

/**
 * Opens `url` in a new page and records page errors and console errors in `page.problems`.
 */
export async function openPage(context, url) {
  const page = await context.newPage();
  page.problems = [];
  page.on('pageerror', (e) => page.problems.push(`pageerror: ${e.message}`));
  page.on('console', (msg) => {
    if (msg.type() === 'error') page.problems.push(`console.error: ${msg.text()}`);
  });
  await page.goto(url, { waitUntil: 'load' });
  return page;
}

export const state = (page) => page.evaluate(() => window.__quadsim ?? null);

/** Waits until `predicate(window.__quadsim, arg)` (run in the page) holds; returns the state. */
export async function waitForState(page, predicate, arg, timeout = 60_000) {
  await page.waitForFunction(
    ([source, a]) => {
      const s = window.__quadsim;
      // eslint-disable-next-line no-new-func
      return s != null && new Function('s', 'arg', `return (${source})(s, arg);`)(s, a);
    },
    [predicate.toString(), arg],
    { timeout, polling: 50 },
  ).catch(async (e) => {
    const last = await state(page).catch(() => null);
    const shown = JSON.stringify(last)?.slice(0, 600);
    throw new Error(`${e.message}\n  waiting for: ${predicate.toString()} (arg ${JSON.stringify(arg)?.slice(0, 200)})\n  last state: ${shown}`);
  });
  return state(page);
}

/** Waits until `n` more frames have been published. */
export async function waitFrames(page, n = 2) {
  const { frame } = await waitForState(page, (s) => typeof s.frame === 'number');
  return waitForState(page, (s, target) => s.frame >= target, frame + n);
}

/** Clicks the centre of a published control rectangle (CSS pixels relative to the canvas). */
export async function clickControl(page, name) {
  const s = await waitForState(page, (s, n) => s.controls && s.controls[n] && s.controls[n].w > 0, name);
  await clickRect(page, s.controls[name]);
}

/** Clicks the centre of a rectangle `r` (CSS pixels relative to the canvas, as published). */
export async function clickRect(page, r) {
  const canvas = await page.locator('#quadsim_canvas').boundingBox();
  const x = canvas.x + r.x + r.w / 2;
  const y = canvas.y + r.y + r.h / 2;
  // Hover first (a frame sees the pointer there), then a quick press and release: waiting a
  // frame in between could exceed egui's click duration when software rendering is slow.
  await page.mouse.move(x, y);
  await waitFrames(page, 1);
  await page.mouse.down();
  await new Promise((resolve) => setTimeout(resolve, 40));
  await page.mouse.up();
  await waitFrames(page, 2);
}

/** Text of the scenario carried by a share link (`?s=v1.<base64url>`, see src/share.rs). */
export function scenarioFromLink(link) {
  const value = new URL(link).searchParams.get('s');
  if (!value?.startsWith('v1.')) throw new Error(`no v1 scenario in ${link}`);
  return Buffer.from(value.slice(3), 'base64url').toString('utf8');
}

/** A link to `base` that carries `toml` as the scenario. */
export function linkForScenario(base, toml, flags = ['webgl']) {
  const query = [...flags, `s=v1.${Buffer.from(toml, 'utf8').toString('base64url')}`].join('&');
  return `${base}?${query}`;
}

/** Counts, in a PNG screenshot, the pixels within `tolerance` (per channel) of each colour. */
export async function countColours(context, png, colours, tolerance = 32) {
  const page = await context.newPage();
  try {
    return await page.evaluate(async ([b64, cols, tol]) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const canvas = document.createElement('canvas');
      canvas.width = img.width;
      canvas.height = img.height;
      const ctx = canvas.getContext('2d');
      ctx.drawImage(img, 0, 0);
      const { data } = ctx.getImageData(0, 0, img.width, img.height);
      const counts = cols.map(() => 0);
      for (let i = 0; i < data.length; i += 4) {
        cols.forEach(([r, g, b], k) => {
          if (Math.abs(data[i] - r) <= tol && Math.abs(data[i + 1] - g) <= tol && Math.abs(data[i + 2] - b) <= tol) {
            counts[k] += 1;
          }
        });
      }
      return counts;
    }, [png.toString('base64'), colours, tolerance]);
  } finally {
    await page.close();
  }
}
