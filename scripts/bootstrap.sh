#!/usr/bin/env bash
# Create .venv/ in the repo root and install lipidflow (editable) with its test, sweep and docs extras.
# Idempotent: re-installs only when pyproject.toml changed.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
py=${PYTHON:-python3}
"$py" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "lipidflow needs Python >= 3.11")'
if [ ! -x "$root/.venv/bin/python" ]; then
  echo "lipidflow: creating $root/.venv" >&2
  "$py" -m venv "$root/.venv"
fi
stamp="$root/.venv/.lipidflow-install-stamp"
want=$(cat "$root/pyproject.toml" | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ] || [ ! -x "$root/.venv/bin/lipidflow" ]; then
  echo "lipidflow: installing into .venv (first run takes a minute)" >&2
  "$root/.venv/bin/python" -m pip install -q --upgrade pip
  "$root/.venv/bin/python" -m pip install -q -e "$root[test,sweep,docs]"
  echo "$want" > "$stamp"
fi
