// What the browser probes share: Debian's Chromium and its flags, MIME types, a file lookup that
// cannot escape its root, and the console messages that say nothing about a world.
import fsp from 'node:fs/promises';
import path from 'node:path';

export const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
export const FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--no-first-run', '--disable-quic', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'];

export const MIME = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8', '.json': 'application/json', '.wasm': 'application/wasm', '.x3d': 'model/x3d+xml',
  '.wrl': 'model/vrml', '.x3dv': 'model/x3d-vrml', '.png': 'image/png', '.jpg': 'image/jpeg', '.svg': 'image/svg+xml',
  '.ttf': 'font/ttf', '.otf': 'font/otf', '.woff': 'font/woff', '.woff2': 'font/woff2', '.xml': 'application/xml', '.zip': 'application/zip', '.webm': 'video/webm' };
export const mime = (file) => MIME[path.extname(file).toLowerCase()] || 'application/octet-stream';

// A file below root, or null (no escaping the root with "..").
export async function fileUnder(root, rel) {
  const file = path.resolve(root, '.' + path.posix.normalize('/' + rel));
  if (file !== root && !file.startsWith(root + path.sep)) return null;
  try { return (await fsp.stat(file)).isFile() ? file : null; } catch { return null; }
}

// Messages that are NOT about the world and are dropped (each with its reason). Everything else
// of type error/warning (and every page error, failed request and HTTP error) is reported.
const HARMLESS = [
  // ANGLE/SwiftShader (software WebGL, no GPU here) reports that reading pixels back stalls the
  // pipeline; it is emitted for the screenshot/readPixels of any WebGL page and says nothing
  // about the scene.
  [/^\[\.WebGL-[0-9a-fx]+\]GL Driver Message \(OpenGL, Performance, GL_CLOSE_PATH_NV, High\): GPU stall due to ReadPixels( \(this message will no longer repeat\))?$/,
    'SwiftShader performance note on ReadPixels (software rendering)'],
];
export const harmless = (text) => { for (const [re, why] of HARMLESS) if (re.test(text)) return why; return null; };

