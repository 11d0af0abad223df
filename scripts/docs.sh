#!/usr/bin/env bash
# Build the documentation site (static HTML, works offline) into docs/_build/html, or into the folder given.
# Installs what it needs into .venv (the docs extra; MathJax once from the npm registry); warnings are errors and
# the gallery examples are executed. Open docs/_build/html/index.html in a browser.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$root/docs/_build/html}
bash "$root/scripts/bootstrap.sh"
mj_version=3.2.2
mj_dir="$root/.venv/share/lipidflow-docs"
if [ ! -f "$mj_dir/mathjax/tex-svg-full.js" ] || [ "$(cat "$mj_dir/mathjax/VERSION" 2>/dev/null)" != "$mj_version" ]; then
  command -v npm >/dev/null || { echo "lipidflow docs: npm (Node.js) is needed once, to fetch MathJax $mj_version" >&2; exit 2; }
  tmp=$(mktemp -d)
  echo "lipidflow docs: fetching MathJax $mj_version (npm)" >&2
  (cd "$tmp" && npm pack --silent "mathjax@$mj_version" >/dev/null && tar xzf "mathjax-$mj_version.tgz" package/es5/tex-svg-full.js package/LICENSE)
  mkdir -p "$mj_dir/mathjax"
  cp "$tmp/package/es5/tex-svg-full.js" "$tmp/package/LICENSE" "$mj_dir/mathjax/"
  echo "$mj_version" > "$mj_dir/mathjax/VERSION"
  rm -rf "$tmp"
fi
cd "$root"
export LIPIDFLOW_MATHJAX_DIR="$mj_dir" MPLBACKEND=Agg
# one thread per example run; the docs build is not a benchmark
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} NGS_NUM_THREADS=${NGS_NUM_THREADS:-1}
doctrees=$(mktemp -d)   # a fresh environment every build (-E): no warning is hidden by a cached page
trap 'rm -rf "$doctrees"' EXIT
"$root/.venv/bin/python" -m sphinx -E -W --keep-going -q -b html "$root/docs" "$out" -d "$doctrees"
echo "lipidflow docs: built $out/index.html" >&2
