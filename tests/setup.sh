#!/bin/sh
# Install everything the test suite needs, from scratch and idempotently:
#   the package with its test extras (into the current Python), Debian's Chromium, Xvfb and
#   view3dscene (Castle's tovrmlx3d) when missing, and the pinned npm packages of tests/viewers.
# Debian's packages install in the background while pip installs (neither waits on the other).
set -eu
cd "$(dirname "$0")/.."

need_apt=""
for p in chromium xvfb xauth view3dscene fonts-dejavu-core; do
  dpkg -s "$p" >/dev/null 2>&1 || need_apt="$need_apt $p"
done
apt_log=$(mktemp)
(
  if [ -n "$need_apt" ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $need_apt >/dev/null
  fi
) >"$apt_log" 2>&1 &
apt_job=$!

python -m pip install --disable-pip-version-check -q -e '.[test]'
# JuPedSim, the peer whose files the tests read and write, without the Qt and VTK of its viewer
# (1.2 GB, half of the install's time, never imported by the tests)
python -m pip install --disable-pip-version-check -q --no-deps 'jupedsim>=1.4'
sh tests/viewers/install.sh

wait "$apt_job" || { cat "$apt_log" >&2; echo "tests/setup.sh: apt-get install$need_apt failed" >&2; exit 1; }
rm -f "$apt_log"
