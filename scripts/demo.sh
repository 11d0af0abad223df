#!/usr/bin/env bash
# Quick start 1: install if needed, then relax the coarse l=5, m=3 perturbed sphere with the NSH model.
# Writes runs/demo-<timestamp>/ (energy.csv, energy.png, paraview/fields.pvd, summary.json); never overwrites.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
cd "$root"
out="runs/demo-$(date +%Y%m%d-%H%M%S)"
exec "$root/.venv/bin/lipidflow" run examples/nsh_sym_demo.toml --out "$out" "$@"
