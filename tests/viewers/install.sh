#!/bin/sh
# Install the browser-side test dependencies (npm packages pinned in package.json) into
# tests/viewers/node_modules. Idempotent: does nothing when the pinned versions are present.
# playwright-core downloads no browser; the tests drive Debian's /usr/bin/chromium.
set -eu
cd "$(dirname "$0")"
command -v npm >/dev/null 2>&1 || { echo "tests/viewers/install.sh: npm (Node.js >= 20) is required" >&2; exit 1; }

# Every dependency of package.json present at exactly its pinned version?
up_to_date() {
  node -e '
    const deps = require("./package.json").dependencies;
    for (const [name, version] of Object.entries(deps)) {
      let found = null;
      try { found = require(`./node_modules/${name}/package.json`).version; } catch {}
      if (found !== version) process.exit(1);
    }' 2>/dev/null
}

if up_to_date; then
  echo "tests/viewers/install.sh: node_modules up to date"
else
  echo "tests/viewers/install.sh: npm install"
  npm install --no-audit --no-fund --no-package-lock --loglevel=error
  up_to_date || { echo "tests/viewers/install.sh: node_modules do not match package.json" >&2; exit 1; }
fi
