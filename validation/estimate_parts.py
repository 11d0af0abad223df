"""Every attempt (accepted or rejected) of the adaptive BDF2 estimate on the paper experiment, per quantity
(docs/numerics.md §15.3): shows V dominating X·ν and, after a rejection, a V estimate that stops shrinking with τ
(the area feedback's drift/τ term; compare ``--no-area-correction``).

    python validation/estimate_parts.py nsh 0.2 3e-4 0.0081      # model, maxh, tol, t_end
    python validation/estimate_parts.py nsh 0.3 3e-4 0.0081 --no-area-correction
    python validation/estimate_parts.py nsh 0.5 1e-3 0.05 --set constraints.area_relaxation_time=0.05
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import lipidflow
from lipidflow.config import apply_overrides
from lipidflow.timestepping import error

sys.path.insert(0, str(Path(__file__).resolve().parent))
from time_accuracy import paper_config  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", choices=["nsh", "nsh_asym", "be", "lh"])
    ap.add_argument("maxh", type=float)
    ap.add_argument("tol", type=float)
    ap.add_argument("t_end", type=float)
    ap.add_argument("--no-area-correction", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config override, repeatable")
    args = ap.parse_args(argv)
    finish = error.LocalErrorEstimator.finish

    def traced(self, tau):
        err = finish(self, tau)
        print(f"steps done {self.done}  τ = {tau:.3e}  err = {err}  " +
              "  ".join(f"{k}: {v:.2e}" for k, v in self.parts.items()), flush=True)
        return err

    error.LocalErrorEstimator.finish = traced
    cfg = paper_config(args.model, "bdf2", args.maxh, t_end=args.t_end, dt=1e-3, adaptive=True, tol=args.tol,
                       dt_max=0.05)
    if args.no_area_correction:
        cfg["solver"] = {"area_correction": False}
    cfg = apply_overrides(cfg, args.set, "estimate_parts")
    lipidflow.build_simulation(lipidflow.parse_config(cfg)).run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
