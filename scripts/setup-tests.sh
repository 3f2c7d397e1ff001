#!/usr/bin/env bash
# Test set-up for the human-on-the-loop suite (tests/rosbridge, tests/study, tests/live): Debian chromium for the browser test and the
# npm packages (roslib, ws, @foxglove/rosmsg) of the Node rosbridge client tests, axe-core (the browser tests'
# accessibility check), roslibpy's upstream test suite. Idempotent: re-running changes nothing.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x /usr/bin/chromium ]; then
  echo "setup-tests: installing Debian chromium"
  SUDO=""
  if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends chromium
else
  echo "setup-tests: chromium present ($(/usr/bin/chromium --version 2>/dev/null || echo unknown version))"
fi

if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "setup-tests: installing Debian nodejs and npm"
  SUDO=""
  if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends nodejs npm
fi
# roslibpy's own test suite (tests/ of its sdist) for tests/rosbridge/test_roslibpy_upstream.py, unpacked in
# test-artifacts/roslibpy-<installed version>
RLP_VERSION="$(python -c 'from importlib.metadata import version; print(version("roslibpy"))')"
RLP_DIR="test-artifacts/roslibpy-${RLP_VERSION}"
if [ ! -d "${RLP_DIR}/tests/ros2" ]; then
  echo "setup-tests: fetching roslibpy ${RLP_VERSION}'s sdist for its test suite"
  RLP_TMP="$(mktemp -d)"
  python -m pip download "roslibpy==${RLP_VERSION}" --no-deps --no-binary :all: -q -d "${RLP_TMP}"
  mkdir -p test-artifacts
  tar xzf "${RLP_TMP}/roslibpy-${RLP_VERSION}.tar.gz" -C test-artifacts
  rm -rf "${RLP_TMP}"
else
  echo "setup-tests: roslibpy ${RLP_VERSION}'s test suite present (${RLP_DIR})"
fi

cd tests/node
if [ -f package-lock.json ]; then
  npm ci --no-audit --no-fund
else
  npm install --no-audit --no-fund
fi
node -e 'Promise.all([import("roslib"), import("@foxglove/rosmsg"), import("ws")]).then(() => console.log("setup-tests: roslib, @foxglove/rosmsg, ws importable"))'
test -f node_modules/axe-core/axe.min.js && echo "setup-tests: axe-core $(node -p 'require("axe-core/package.json").version') present"
# a marker the test suite reads: the set-up ran, so missing tools are failures, not skips
touch node_modules/.mrsched-setup-done
