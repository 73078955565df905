#!/bin/sh
# Install everything the test suite needs, from scratch and idempotently:
#   the package with its test extras (into the current Python), Debian's Chromium, Xvfb and
#   view3dscene (Castle's tovrmlx3d) when missing, and the pinned npm packages of tests/viewers.
set -eu
cd "$(dirname "$0")/.."

python -m pip install --disable-pip-version-check -q -e '.[test]'

need_apt=""
for p in chromium xvfb xauth view3dscene fonts-dejavu-core; do
  dpkg -s "$p" >/dev/null 2>&1 || need_apt="$need_apt $p"
done
if [ -n "$need_apt" ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $need_apt >/dev/null
fi

sh tests/viewers/install.sh
