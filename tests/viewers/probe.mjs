#!/usr/bin/env node
// Browser probe for vrmlgen's generated worlds (used by tests/test_viewers.py).
//
// Runs a world or a page in headless Debian Chromium (/usr/bin/chromium, driven by the npm
// package playwright-core, which downloads no browser), reads field values back through the
// viewer's own API at chosen times, and prints ONE JSON object on stdout.
//
//   node probe.mjs xite WORLD.wrl|WORLD.x3d [options]
//       Loads the world into X_ITE (an <x3d-canvas> page made here) under Playwright's fake
//       clock, so time is controlled: --at T reads the fields T seconds (of page time) after
//       the world finished loading. The world's own TimeSensors and Scripts run.
//   node probe.mjs page PAGE.html [options]
//       Loads a generated page as it is (X3DOM page or X_ITE page), waits for its player
//       (window.vrmlgen), then for each --at T calls vrmlgen.pause(); vrmlgen.show(T) and for
//       each --slider T moves the #vrmlgen-slider to T (value + "input" event, as a user's drag
//       does), waits two frames and reads the fields.
//
// options (lists are comma separated and the options may be repeated):
//   --at T[,T...]        times in seconds (sorted ascending in xite mode)
//   --field DEF.field[,...]  fields to read at each time
//   --slider T[,T...]    (page) slider positions to test after the --at times
//   --clock DEF          (xite) TimeSensor whose state is read at each time [default CLOCK]
//   --origin load|start  (xite) --at counts from the end of the load [default], or from the
//                        clock's startTime as read a few frames after the load
//   --click F[,F...]     (page) mouse clicks on the slider track at fraction F of its width
//   --screenshot F.png   where to write the screenshot (always taken, after the last time)
//   --size WxH           viewer size in xite mode [default 480x360]
//   --window WxH         (page) the browser window [default 640x480]; the JSON's "layout" has the
//                        window and the boxes of the canvas and the player's controls
//   --resize WxH         (page) then resize the window to this and report "layoutResized" too
//   (page) a page that shows its #vrmlgen-error note (its viewer did not load) ends the wait:
//   the JSON has "errorNote", its text
//   --timeout S          load timeout [default 60]
//   --disk               (page) open the page from the disk (file://) instead of the server
//
// Network: a static server on 127.0.0.1 (ephemeral port) serves the file's directory under
// /world/. Every request that is not to that server is aborted, except that x3dom.js / x3dom.css
// and x_ite.min.js (from ANY host, e.g. a page's CDN address) are answered from the local npm
// copies; after x_ite.min.js was served from some URL prefix, every request under that prefix
// is answered from node_modules/x_ite/dist (X_ITE loads its components lazily relative to its
// own URL). A page that asks for a different version than the one installed gets an error.
//
// Node 20 has no Float16Array, which X_ITE 15 needs -- but X_ITE runs in Chromium here (which
// has it), never in Node, so no polyfill is needed.
//
// Exit status: 0 when the JSON describes the run (whatever it found), 2 bad usage, 3 harness
// failure (JSON has "harnessError").
import http from 'node:http';
import fs from 'node:fs';
import fsp from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import { CHROMIUM, FLAGS, fileUnder, harmless, mime } from './chromium.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const MODULES = path.join(HERE, 'node_modules');
const XITE_DIST = path.join(MODULES, 'x_ite', 'dist');
const X3DOM_DIR = path.join(MODULES, 'x3dom');
const version = (pkg) => JSON.parse(fs.readFileSync(path.join(MODULES, pkg, 'package.json'), 'utf8')).version;

// ---------------------------------------------------------------- arguments
function parse(argv) {
  const o = { mode: argv[0], file: argv[1], at: [], field: [], slider: [], click: [], clock: 'CLOCK', origin: 'load',
    screenshot: null, size: '480x360', window: '640x480', resize: null, timeout: 60, disk: false };
  const lists = new Set(['at', 'field', 'slider', 'click']);
  for (let i = 2; i < argv.length; i++) {
    const m = /^--([a-z]+)(?:=(.*))?$/s.exec(argv[i]);
    if (!m || !(m[1] in o) || m[1] === 'mode' || m[1] === 'file') throw new Error(`unknown argument ${argv[i]}`);
    if (m[1] === 'disk') { o.disk = true; continue; }
    const v = m[2] !== undefined ? m[2] : argv[++i];
    if (v === undefined) throw new Error(`${argv[i - 1]} needs a value`);
    if (lists.has(m[1])) o[m[1]].push(...v.split(',').filter((s) => s !== ''));
    else o[m[1]] = v;
  }
  o.at = o.at.map(Number);
  o.slider = o.slider.map(Number);
  o.click = o.click.map(Number);
  if (!['load', 'start'].includes(o.origin)) throw new Error('--origin is load or start');
  o.timeout = Number(o.timeout);
  if (!['xite', 'page'].includes(o.mode) || !o.file) throw new Error('usage: probe.mjs xite|page FILE [--at T,...] [--field DEF.field,...] [--slider T,...]');
  if ([...o.at, ...o.slider, ...o.click].some((t) => !Number.isFinite(t))) throw new Error('--at / --slider need numbers');
  return o;
}

// ---------------------------------------------------------------- static server (127.0.0.1 only)
async function serve(worldDir, pages) {
  const server = http.createServer(async (req, res) => {
    const p = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
    // Chromium asks for /favicon.ico by itself: answer "no content" rather than 404 so that no
    // console error has to be filtered out.
    if (p === '/favicon.ico') { res.writeHead(204); res.end(); return; }
    if (p in pages) { res.writeHead(200, { 'Content-Type': mime(p), 'Cache-Control': 'no-store' }); res.end(pages[p]); return; }
    const file = p.startsWith('/world/') ? await fileUnder(worldDir, p.slice('/world/'.length))
      : p.startsWith('/x_ite/') ? await fileUnder(XITE_DIST, p.slice('/x_ite/'.length)) : null;
    if (!file) { res.writeHead(404, { 'Content-Type': 'text/plain' }); res.end('not found'); return; }
    res.writeHead(200, { 'Content-Type': mime(file), 'Cache-Control': 'no-store' });
    fs.createReadStream(file).pipe(res);
  });
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  return { base: `http://127.0.0.1:${server.address().port}`, close: () => new Promise((ok) => server.close(ok)) };
}

// ---------------------------------------------------------------- browser
async function launch(viewport, requests, messages) {
  const { chromium } = await import(path.join(MODULES, 'playwright-core', 'index.mjs'));
  const profile = await fsp.mkdtemp(path.join(os.tmpdir(), 'vrmlgen-probe-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM, headless: true, args: FLAGS, viewport, deviceScaleFactor: 1 });
  const xitePrefixes = new Set();
  const fulfillFile = (route, file) => route.fulfill({ status: 200, contentType: mime(file), body: fs.readFileSync(file) });
  const wrongVersion = (url, pkg, want) => {
    const m = /(\d+\.\d+\.\d+)/.exec(new URL(url).pathname);
    return m && m[1] !== want ? `${url} asks for ${pkg} ${m[1]}, the harness has ${want}` : null;
  };
  await context.route(() => true, async (route) => {
    const url = route.request().url();
    const u = new URL(url);
    if (u.hostname === '127.0.0.1' || u.protocol === 'file:') { requests.local.push(u.pathname); return route.continue(); }
    let m;
    if ((m = /\/x3dom\.(js|css)$/.exec(u.pathname))) {
      const bad = wrongVersion(url, 'x3dom', version('x3dom'));
      if (bad) { messages.push({ type: 'error', text: bad }); return route.abort('blockedbyclient'); }
      requests.mapped.push(url);
      return fulfillFile(route, path.join(X3DOM_DIR, `x3dom.${m[1]}`));
    }
    if (/\/x_ite\.min\.js$/.test(u.pathname)) {
      const bad = wrongVersion(url, 'x_ite', version('x_ite'));
      if (bad) { messages.push({ type: 'error', text: bad }); return route.abort('blockedbyclient'); }
      xitePrefixes.add(url.slice(0, url.length - 'x_ite.min.js'.length).split('?')[0]);
      requests.mapped.push(url);
      return fulfillFile(route, path.join(XITE_DIST, 'x_ite.min.js'));
    }
    for (const prefix of xitePrefixes) {
      if (!url.startsWith(prefix)) continue;
      const file = await fileUnder(XITE_DIST, url.slice(prefix.length).split(/[?#]/)[0]);
      if (file) { requests.mapped.push(url); return fulfillFile(route, file); }
    }
    requests.aborted.push(url);
    return route.abort('blockedbyclient');
  });
  const page = context.pages()[0] || await context.newPage();
  page.on('console', (msg) => messages.push({ type: msg.type(), text: msg.text() }));
  page.on('pageerror', (err) => messages.push({ type: 'pageerror', text: String(err && err.stack || err) }));
  page.on('requestfailed', (req) => messages.push({ type: 'requestfailed', text: `${req.url()}: ${req.failure() && req.failure().errorText}` }));
  page.on('response', (res) => { if (res.status() >= 400) messages.push({ type: 'httperror', text: `${res.status()} ${res.url()}` }); });
  return { page, close: async () => { await context.close().catch(() => {}); await fsp.rm(profile, { recursive: true, force: true }); } };
}

// Fraction of screenshot pixels that differ from the most common colour (the background).
async function coverage(page, png) {
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = 'data:image/png;base64,' + b64;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width; c.height = img.height;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const px = g.getImageData(0, 0, c.width, c.height).data;
    const n = new Map();
    for (let i = 0; i < px.length; i += 4) { const k = (px[i] << 16) | (px[i + 1] << 8) | px[i + 2]; n.set(k, (n.get(k) || 0) + 1); }
    let bg = 0, most = 0;
    for (const [k, v] of n) if (v > most) { most = v; bg = k; }
    return { width: c.width, height: c.height, colors: n.size, background: '#' + bg.toString(16).padStart(6, '0'),
      nonBackground: 1 - most / (c.width * c.height) };
  }, png.toString('base64'));
}

// ---------------------------------------------------------------- in-page readers
// X_ITE: SAI of the browser of `selector`. Returns {fields, errors, now, clock}.
function readXite({ selector, specs, clock }) {
  const browser = X3D.getBrowser(selector);
  const scene = browser.currentScene;
  const value = (f) => {
    const t = f.getTypeName();
    if (/^SF(Vec|Color|Rotation)/.test(t)) return Array.from(f);
    if (/^MF/.test(t)) return Array.from(f, (v) => (typeof v === 'object' && v !== null ? Array.from(v) : v));
    if (t === 'SFNode') return f.getValue() ? f.getValue().getNodeTypeName() : null;
    return f.valueOf();
  };
  // now: X_ITE's frame time (its internal getCurrentTime; the SAI exposes no currentTime)
  const out = { fields: {}, errors: {}, now: typeof browser.getCurrentTime === 'function' ? browser.getCurrentTime() : null, dateNow: Date.now() / 1000 };
  for (const spec of specs) {
    const [def, name] = spec.split('.');
    try { out.fields[spec] = value(scene.getNamedNode(def).getField(name)); } catch (e) { out.errors[spec] = String(e && e.message || e); }
  }
  if (clock) {
    out.clock = {};
    for (const name of ['enabled', 'loop', 'cycleInterval', 'startTime', 'stopTime', 'isActive', 'cycleTime', 'fraction_changed', 'time', 'elapsedTime']) {
      try { out.clock[name] = value(scene.getNamedNode(clock).getField(name)); } catch { /* field absent (e.g. elapsedTime in VRML97) */ }
    }
  }
  return out;
}

// X3DOM: the DOM field API getFieldValue on [DEF=...] elements.
function readX3dom({ specs }) {
  const conv = (v) => {
    if (v === null || v === undefined || typeof v !== 'object') return v;
    if (typeof v.toAxisAngle === 'function') { const [a, angle] = v.toAxisAngle(); return [a.x, a.y, a.z, angle]; }
    if ('r' in v && 'g' in v && 'b' in v) return [v.r, v.g, v.b];
    if ('x' in v && 'y' in v) return 'z' in v ? ('w' in v ? [v.x, v.y, v.z, v.w] : [v.x, v.y, v.z]) : [v.x, v.y];
    if (typeof v.length === 'number') return Array.from(v, conv);
    return String(v);
  };
  const out = { fields: {}, errors: {} };
  for (const spec of specs) {
    const [def, name] = spec.split('.');
    const el = document.querySelector(`[DEF='${def}']`);
    if (!el || !el._x3domNode) { out.errors[spec] = `no X3DOM node with DEF ${def}`; continue; }
    if (!(name in el._x3domNode._vf)) { out.errors[spec] = `${def} has no field ${name}`; continue; }
    out.fields[spec] = conv(el.getFieldValue(name));
  }
  return out;
}

const frames = (page, n = 2) => page.evaluate((n) => new Promise((ok) => {
  const step = () => (n-- <= 0 ? ok() : requestAnimationFrame(step));
  step();
}), n);

// ---------------------------------------------------------------- mode: X_ITE with a world file
async function probeXite(o, page, base, result) {
  const STEP = 16; // one animation frame of the fake clock, ms
  // Odd anchor (not a multiple of any cycleInterval): a TimeSensor phased on the epoch instead of
  // being restarted at load would show up as a large offset.
  const ANCHOR = Date.parse('2030-01-01T00:00:00Z') + 7777;
  await page.clock.install({ time: ANCHOR });
  await page.goto(`${base}/probe.html`, { waitUntil: 'load', timeout: o.timeout * 1000 });
  await page.clock.pauseAt(ANCHOR + 600_000); // time stands still from here on, unless we move it
  const url = `${base}/world/${encodeURIComponent(path.basename(o.file))}`;
  await page.evaluate((url) => {
    window.__probe = null;
    X3D().then(() => X3D.getBrowser('#world').loadURL(new X3D.MFString(url)))
      .then(() => { window.__probe = { loaded: true }; }, (e) => { window.__probe = { loaded: false, error: String(e && e.message || e) }; });
  }, url);
  const deadline = Date.now() + o.timeout * 1000;
  for (;;) {
    const r = await page.evaluate(() => window.__probe);
    if (r) { result.loaded = r.loaded; if (r.error) result.loadError = r.error; break; }
    if (Date.now() > deadline) { result.loaded = false; result.loadError = 'timeout'; break; }
    await page.clock.runFor(STEP);
  }
  const info = await page.evaluate(() => { const b = X3D.getBrowser('#world'); return { name: b.name, version: b.version, loadTime: Date.now() / 1000 }; });
  result.viewer = `${info.name} ${info.version}`;
  result.loadTime = info.loadTime;
  if (!result.loaded) return;
  // A few ordinary frames first (the world's start-up scripts run on the first frames), then
  // jump to each time (fastForward fires the frame timer once, no frame-by-frame rendering) and
  // render two ordinary frames there.
  await page.clock.runFor(5 * STEP);
  let origin = info.loadTime;
  if (o.origin === 'start') {
    const start = (await page.evaluate(readXite, { selector: '#world', specs: [], clock: o.clock })).clock.startTime;
    // Not (re)started at load: fall back to the load time (the test reports the clock's state).
    if (start > 0) origin = start; else result.originError = `${o.clock}.startTime is ${start}; times count from the load`;
  }
  result.origin = origin;
  result.samples = [];
  for (const t of [...o.at].sort((a, b) => a - b)) {
    const now = await page.evaluate(() => Date.now());
    const target = origin * 1000 + t * 1000;
    if (target - 2 * STEP > now) await page.clock.fastForward(Math.round(target - 2 * STEP - now));
    const left = target - await page.evaluate(() => Date.now());
    if (left > 0) await page.clock.runFor(Math.ceil(left));
    await page.clock.runFor(1);
    const r = await page.evaluate(readXite, { selector: '#world', specs: o.field, clock: o.clock });
    result.samples.push({ t, ...r, sinceLoad: r.dateNow - info.loadTime });
  }
}

// ---------------------------------------------------------------- mode: a generated page as it is
async function probePage(o, page, base, result, messages) {
  // X3DOM only reports problems when showLog is on: switch it on for the page's <x3d> element
  // (its log overlay is hidden so that it does not spoil the screenshot; lines are read below).
  await page.addInitScript(() => {
    document.addEventListener('DOMContentLoaded', () => {
      for (const e of document.querySelectorAll('x3d')) e.setAttribute('showLog', 'true');
      const s = document.createElement('style');
      s.textContent = '.x3dom-log { display: none !important; }';
      document.head.appendChild(s);
    });
  });
  const url = o.disk ? `file://${o.file}` : `${base}/world/${encodeURIComponent(path.basename(o.file))}`;
  await page.goto(url, { waitUntil: 'load', timeout: o.timeout * 1000 });
  const defs = [...new Set(o.field.map((s) => s.split('.')[0]))];
  const deadline = Date.now() + o.timeout * 1000;
  let state, firstPageError = null;
  for (;;) {
    state = await page.evaluate((defs) => {
      const viewer = document.querySelector('x3d-canvas') ? 'x_ite' : (window.x3dom ? 'x3dom' : null);
      let missing = defs;
      if (viewer === 'x3dom') missing = defs.filter((d) => { const e = document.querySelector(`[DEF='${d}']`); return !(e && e._x3domNode); });
      if (viewer === 'x_ite' && window.X3D) {
        const scene = X3D.getBrowser('#vrmlgen-world').currentScene;
        missing = defs.filter((d) => { try { scene.getNamedNode(d); return false; } catch { return true; } });
      }
      const version = viewer === 'x3dom' ? `X3DOM ${x3dom.about.version}` : (viewer === 'x_ite' && window.X3D
        ? (() => { const b = X3D.getBrowser('#vrmlgen-world'); return `${b.name} ${b.version}`; })() : null);
      const canvas = viewer === 'x3dom' ? x3dom.canvases.length > 0 : true;
      const note = document.getElementById('vrmlgen-error');
      const errorNote = note && note.offsetParent !== null ? note.textContent : null;  // shown, not just present
      return { viewer, version, player: !!window.vrmlgen, missing, canvas, errorNote };
    }, defs);
    if (state.errorNote) { result.errorNote = state.errorNote; }
    if (state.errorNote || (state.viewer && state.player && state.canvas && state.missing.length === 0)) break;
    if (Date.now() > deadline) break;
    // An uncaught page error and still no player 5 s later: the page is broken, stop waiting.
    if (firstPageError === null && messages.some((m) => m.type === 'pageerror')) firstPageError = Date.now();
    if (firstPageError !== null && Date.now() - firstPageError > 5000) break;
    await page.waitForTimeout(100);
  }
  result.viewer = state.version;
  result.loaded = !!(state.viewer && state.player && state.canvas && state.missing.length === 0);
  if (!result.loaded) { result.loadError = `not ready: ${JSON.stringify(state)}`; return; }
  result.layout = await layout(page);
  if (o.resize) {
    const [rw, rh] = o.resize.split('x').map(Number);
    await page.setViewportSize({ width: rw, height: rh });
    await page.waitForTimeout(300);
    await frames(page, 2);
    result.layoutResized = await layout(page);
  }
  const read = state.viewer === 'x3dom' ? (specs) => page.evaluate(readX3dom, { specs })
    : (specs) => page.evaluate(readXite, { selector: '#vrmlgen-world', specs, clock: null });
  // The player starts playing at load: its time must advance by itself.
  const t0 = await page.evaluate(() => window.vrmlgen.time());
  await page.waitForTimeout(500);
  result.autoplay = { before: t0, after: await page.evaluate(() => window.vrmlgen.time()), duration: await page.evaluate(() => window.vrmlgen.duration) };
  await page.evaluate(() => window.vrmlgen.pause());
  result.samples = [];
  for (const t of o.at) {
    await page.evaluate((t) => { window.vrmlgen.pause(); window.vrmlgen.show(t); }, t);
    await frames(page, 2);
    const r = await read(o.field);
    result.samples.push({ t, playerTime: await page.evaluate(() => window.vrmlgen.time()), ...r });
  }
  result.sliderSamples = [];
  for (const t of o.slider) {
    await page.evaluate((t) => {
      const s = document.getElementById('vrmlgen-slider');
      s.value = String(t);
      s.dispatchEvent(new Event('input', { bubbles: true }));
    }, t);
    await frames(page, 2);
    const r = await read(o.field);
    const ui = await page.evaluate(() => ({ playerTime: window.vrmlgen.time(), slider: Number(document.getElementById('vrmlgen-slider').value),
      label: document.getElementById('vrmlgen-time').textContent }));
    result.sliderSamples.push({ t, ...ui, ...r });
  }
  // Real mouse clicks on the slider (hit testing, default action and the input event together).
  result.clickSamples = [];
  const slider = page.locator('#vrmlgen-slider');
  for (const f of o.click) {
    const box = await slider.boundingBox();
    await slider.click({ position: { x: f * box.width, y: box.height / 2 } });
    await frames(page, 2);
    const r = await read(o.field);
    const ui = await page.evaluate(() => ({ playerTime: window.vrmlgen.time(), slider: Number(document.getElementById('vrmlgen-slider').value),
      playing: document.getElementById('vrmlgen-play').textContent }));
    result.clickSamples.push({ fraction: f, ...ui, ...r });
  }
  if (state.viewer === 'x3dom') {
    const log = await page.evaluate(() => Array.from(document.querySelectorAll('.x3dom-log p'), (e) => e.textContent));
    result.x3domLog = log.filter((l) => !/^INFO/.test(l));
    result.x3domInfoLines = log.length - result.x3domLog.length;
  }
}

// The window and the boxes (x, y, width, height in CSS pixels) of the canvas and the controls.
function layout(page) {
  return page.evaluate(() => {
    const box = (id) => { const e = document.getElementById(id); if (!e) return null; const r = e.getBoundingClientRect();
      return { x: r.x, y: r.y, width: r.width, height: r.height }; };
    const canvas = document.querySelector('#vrmlgen-world canvas');
    const c = canvas ? canvas.getBoundingClientRect() : null;
    return { window: { width: window.innerWidth, height: window.innerHeight }, scrollWidth: document.documentElement.scrollWidth,
      world: box('vrmlgen-world'), canvas: c && { x: c.x, y: c.y, width: c.width, height: c.height },
      controls: Object.fromEntries(['vrmlgen-play', 'vrmlgen-slider', 'vrmlgen-time', 'vrmlgen-speed', 'vrmlgen-loop'].map((id) => [id, box(id)])) };
  });
}

// ---------------------------------------------------------------- main
let o;
try { o = parse(process.argv.slice(2)); } catch (e) { console.error(String(e.message)); process.exit(2); }
o.file = path.resolve(o.file);
const result = { mode: o.mode, file: o.file, packages: { x_ite: version('x_ite'), x3dom: version('x3dom'), 'playwright-core': version('playwright-core') } };
const messages = [];
const requests = { local: [], mapped: [], aborted: [] };
let srv, br, code = 0;
const t0 = Date.now();
try {
  const [w, h] = o.size.split('x').map(Number);
  const probeHtml = `<!DOCTYPE html><html><head><meta charset="utf-8"><title>vrmlgen probe</title>
<script src="/x_ite/x_ite.min.js"></script>
<style>html, body { margin: 0; background: #fff; } x3d-canvas { display: block; width: ${w}px; height: ${h}px; }</style>
</head><body><x3d-canvas id="world" splashScreen="false" notifications="false" contextMenu="false" timings="false"></x3d-canvas></body></html>`;
  srv = await serve(path.dirname(o.file), { '/probe.html': probeHtml });
  const [ww, wh] = o.window.split('x').map(Number);
  br = await launch(o.mode === 'xite' ? { width: w, height: h } : { width: ww, height: wh }, requests, messages);
  if (o.mode === 'xite') await probeXite(o, br.page, srv.base, result);
  else await probePage(o, br.page, srv.base, result, messages);
  if (result.loaded) {
    const shot = o.screenshot || path.join(os.tmpdir(), `vrmlgen-probe-${process.pid}.png`);
    const target = br.page.locator(o.mode === 'xite' ? '#world' : '#vrmlgen-world');
    const png = await target.screenshot({ path: shot, timeout: 30000 });
    result.screenshot = shot;
    result.pixels = await coverage(br.page, png);
  }
} catch (e) {
  result.harnessError = String(e && e.stack || e);
  code = 3;
} finally {
  if (br) await br.close();
  if (srv) await srv.close();
}
const errors = [], warnings = [], ignored = [];
for (const m of messages) {
  const why = harmless(m.text);
  if (why) { ignored.push({ text: m.text, reason: why }); continue; }
  if (['error', 'pageerror', 'requestfailed', 'httperror'].includes(m.type)) errors.push(`${m.type}: ${m.text}`);
  else if (m.type === 'warning') warnings.push(m.text);
}
for (const line of result.x3domLog || []) {
  if (/^(ERROR|EXCEPTION)/.test(line)) errors.push(`x3dom log: ${line}`);
  else if (/^WARNING/.test(line)) warnings.push(`x3dom log: ${line}`);
}
result.console = { errors, warnings, ignored, other: messages.filter((m) => !['error', 'pageerror', 'requestfailed', 'httperror', 'warning'].includes(m.type)).map((m) => `${m.type}: ${m.text}`) };
result.requests = { mapped: requests.mapped, aborted: requests.aborted, local: requests.local.length };
result.wallSeconds = (Date.now() - t0) / 1000;
// exit only once stdout is flushed (a pipe is written asynchronously; exiting early truncates it)
process.stdout.write(JSON.stringify(result) + '\n', () => process.exit(code));
