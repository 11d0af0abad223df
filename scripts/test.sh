#!/usr/bin/env bash
# Quick start 2: install if needed, then run the default test suite (slow tests: scripts/test.sh -m slow).
# The suite builds the docs and opens them in Debian's headless Chromium: installed here with apt-get when missing
# and running as root (elsewhere, install the package `chromium` yourself; the browser test is skipped without it).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
if ! command -v chromium >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "lipidflow: installing Debian's chromium for the docs browser test" >&2
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
cd "$root"
exec "$root/.venv/bin/python" -m pytest "$@"
