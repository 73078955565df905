#!/usr/bin/env node
// AR preview probe for vrmlgen's baked marker worlds (used by tests/test_markers_viewer.py).
//
//   node ar_probe.mjs PAGE.html OUT_PREFIX [--hide DEF] [--timeout S]
//
// Loads the page in headless Debian Chromium (/usr/bin/chromium via playwright-core, the same
// set-up as probe.mjs: a 127.0.0.1 server for the page's folder, x3dom.js/css answered from the
// local npm copy, every other request aborted), waits until X3DOM has drawn the scene with all
// downloads (the backdrop texture) done, and screenshots the X3DOM canvas to OUT_PREFIX.scene.png;
// then sets render="false" on the node DEF --hide (default SCENE) and screenshots again to
// OUT_PREFIX.backdrop.png (the photo alone). Prints one JSON object: the files, the canvas size,
// console errors/warnings, aborted requests. Exit 0 when the JSON describes the run, 2 bad usage,
// 3 harness failure.
import http from 'node:http';
import fs from 'node:fs';
import fsp from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import { CHROMIUM, FLAGS, fileUnder, harmless, mime } from './chromium.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const MODULES = path.join(HERE, 'node_modules');

const argv = process.argv.slice(2);
if (argv.length < 2) { console.error('usage: ar_probe.mjs PAGE.html OUT_PREFIX [--hide DEF] [--timeout S]'); process.exit(2); }
const [pageFile, prefix] = [path.resolve(argv[0]), path.resolve(argv[1])];
const opt = { hide: 'SCENE', timeout: 60 };
for (let i = 2; i < argv.length; i += 2) opt[argv[i].replace(/^--/, '')] = argv[i + 1];

const root = path.dirname(pageFile);
const server = http.createServer(async (req, res) => {
  const p = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
  if (p === '/favicon.ico') { res.writeHead(204); res.end(); return; }
  const file = await fileUnder(root, p);
  if (!file) { res.writeHead(404); res.end(); return; }
  res.writeHead(200, { 'Content-Type': mime(file), 'Cache-Control': 'no-store' });
  fs.createReadStream(file).pipe(res);
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const base = `http://127.0.0.1:${server.address().port}`;
const result = { page: pageFile, errors: [], warnings: [], aborted: [] };
let code = 0, context, profile;
try {
  const { chromium } = await import(path.join(MODULES, 'playwright-core', 'index.mjs'));
  profile = await fsp.mkdtemp(path.join(os.tmpdir(), 'vrmlgen-ar-'));
  context = await chromium.launchPersistentContext(profile, { executablePath: CHROMIUM, headless: true, args: FLAGS,
    viewport: { width: 1600, height: 1000 }, deviceScaleFactor: 1 });
  await context.route(() => true, (route) => {
    const u = new URL(route.request().url());
    if (u.hostname === '127.0.0.1') return route.continue();
    const m = /\/x3dom\.(js|css)$/.exec(u.pathname);
    if (m) return route.fulfill({ status: 200, contentType: mime(`x3dom.${m[1]}`), body: fs.readFileSync(path.join(MODULES, 'x3dom', `x3dom.${m[1]}`)) });
    result.aborted.push(u.href);
    return route.abort('blockedbyclient');
  });
  const page = context.pages()[0] || await context.newPage();
  page.on('console', (msg) => {
    if (harmless(msg.text())) return;
    if (msg.type() === 'error') result.errors.push(msg.text());
    if (msg.type() === 'warning') result.warnings.push(msg.text());
  });
  page.on('pageerror', (e) => result.errors.push(String(e)));
  await page.goto(`${base}/${encodeURIComponent(path.basename(pageFile))}`, { waitUntil: 'load', timeout: opt.timeout * 1000 });
  const ready = () => page.evaluate(() => {
    const c = window.x3dom && x3dom.canvases && x3dom.canvases[0];
    return !!(c && c.doc && c.doc._viewarea && c.doc.downloadCount === 0 && window.vrmlgen);
  });
  const deadline = Date.now() + opt.timeout * 1000;
  while (!(await ready())) {
    if (Date.now() > deadline) throw new Error('X3DOM did not finish loading');
    await page.waitForTimeout(100);
  }
  await page.evaluate(() => window.vrmlgen.pause());
  const settle = async () => {
    await page.waitForTimeout(300);
    await page.evaluate(() => new Promise((ok) => { let n = 5; const f = () => (n-- <= 0 ? ok() : requestAnimationFrame(f)); f(); }));
  };
  await settle();
  const canvas = page.locator('x3d canvas').first();
  const box = await canvas.boundingBox();
  result.canvas = { width: Math.round(box.width), height: Math.round(box.height) };
  result.scene = `${prefix}.scene.png`;
  await canvas.screenshot({ path: result.scene });
  const hidden = await page.evaluate((def) => {
    const e = document.querySelector(`[DEF='${def}']`);
    if (!e) return false;
    e.setAttribute('render', 'false');
    return true;
  }, opt.hide);
  if (!hidden) throw new Error(`no node DEF ${opt.hide}`);
  await settle();
  result.backdrop = `${prefix}.backdrop.png`;
  await canvas.screenshot({ path: result.backdrop });
} catch (e) {
  result.harnessError = String(e && e.stack || e);
  code = 3;
} finally {
  if (context) await context.close().catch(() => {});
  if (profile) await fsp.rm(profile, { recursive: true, force: true });
  server.close();
}
process.stdout.write(JSON.stringify(result) + '\n');
process.exit(code);
