#!/usr/bin/env bash
# Quick start 2: install if needed, then run the default test suite (slow tests: scripts/test.sh -m slow).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
cd "$root"
exec "$root/.venv/bin/python" -m pytest "$@"
