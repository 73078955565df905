#!/usr/bin/env node
// Times a generated page in headless Debian Chromium (software WebGL), for bench_pages.py.
//
//   node benchmarks/page_timing.mjs PAGE.html [--timeout S] [--play S] [--window WxH]
//
// The page's folder is served on 127.0.0.1 and every other request is refused, so the page must
// be self-contained (`vrmlgen export --self-contained`). Prints one JSON object:
//   load   seconds from the start of navigation until the player is running and two animation
//          frames have been drawn after it started (the world is on screen and moving)
//   frame  median seconds between animation frames over --play seconds of playing [default 3]
//   pause  seconds from a real mouse click on Pause until the first animation frame after the
//          click was handled (the label says Play and the motion stops from that frame on)
//   error  what went wrong instead, if anything
// Uses the npm packages of tests/viewers (sh tests/setup.sh installs them).
import http from 'node:http';
import fs from 'node:fs';
import fsp from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const VIEWERS = path.join(path.dirname(fileURLToPath(import.meta.url)), '..', 'tests', 'viewers');
const { CHROMIUM, FLAGS, fileUnder, mime } = await import(path.join(VIEWERS, 'chromium.mjs'));
const { chromium } = await import(path.join(VIEWERS, 'node_modules', 'playwright-core', 'index.mjs'));

const args = process.argv.slice(2);
const option = (name, fallback) => { const i = args.indexOf(`--${name}`); return i >= 0 ? args[i + 1] : fallback; };
const file = path.resolve(args[0] || '');
const timeout = Number(option('timeout', 120)) * 1000, play = Number(option('play', 3)) * 1000;
const [width, height] = option('window', '1100x800').split('x').map(Number);

const root = path.dirname(file);
const server = http.createServer(async (req, res) => {
  const found = await fileUnder(root, decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname));
  if (!found) { res.writeHead(404); res.end(); return; }
  res.writeHead(200, { 'Content-Type': mime(found) });
  fs.createReadStream(found).pipe(res);
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const base = `http://127.0.0.1:${server.address().port}`;
const profile = await fsp.mkdtemp(path.join(os.tmpdir(), 'vrmlgen-timing-'));
const context = await chromium.launchPersistentContext(profile, { executablePath: CHROMIUM, headless: true, args: FLAGS,
  viewport: { width, height }, deviceScaleFactor: 1 });
const result = { page: path.basename(file) };
try {
  await context.route(() => true, (route) => (new URL(route.request().url()).origin === base ? route.continue() : route.abort()));
  const page = context.pages()[0] || await context.newPage();
  // a capturing listener sees the click before the player does; the frame after the player's
  // handler is the first that can show the pause
  await page.addInitScript(() => {
    document.addEventListener('click', (e) => {
      if (e.target.id !== 'vrmlgen-play') return;
      const clicked = e.timeStamp;
      setTimeout(() => requestAnimationFrame(() => { window.__paused = (performance.now() - clicked) / 1000; }), 0);
    }, true);
  });
  await page.goto(`${base}/${encodeURIComponent(path.basename(file))}`, { timeout });
  await page.waitForFunction(() => window.vrmlgen || document.getElementById('vrmlgen-error'), null, { timeout, polling: 100 });
  const note = await page.evaluate(() => document.getElementById('vrmlgen-error')?.textContent);
  if (note) throw new Error(note);
  result.load = await page.evaluate(() => new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(() => ok(performance.now() / 1000)))));
  result.frame = await page.evaluate((play) => new Promise((ok) => {
    const stamps = [], end = performance.now() + play;
    const tick = (now) => { stamps.push(now); if (now < end) requestAnimationFrame(tick); else ok(stamps); };
    requestAnimationFrame(tick);
  }).then((stamps) => {
    const gaps = stamps.slice(1).map((t, i) => t - stamps[i]).sort((a, b) => a - b);
    return gaps.length ? gaps[gaps.length >> 1] / 1000 : null;
  }), play);
  const box = await page.locator('#vrmlgen-play').boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  await page.waitForFunction(() => window.__paused !== undefined, null, { timeout, polling: 50 });
  result.pause = await page.evaluate(() => window.__paused);
  result.label = await page.evaluate(() => document.getElementById('vrmlgen-play').textContent);
} catch (e) {
  result.error = String(e && e.message || e).split('\n')[0];
} finally {
  await context.close().catch(() => {});
  await fsp.rm(profile, { recursive: true, force: true });
  server.close();
}
process.stdout.write(JSON.stringify(result) + '\n', () => process.exit(0));
