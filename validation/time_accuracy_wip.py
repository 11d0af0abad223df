# WIP (issue 10, not landed): EOC in tau of U_H, volume, area for the l = 2 mode; usage: python validation/time_accuracy_wip.py RHO AREA_CORRECTION(0|1)
import sys, numpy as np, lipidflow
rho = float(sys.argv[1]); ac = sys.argv[2] == "1"
T = 0.4
def run(scheme, n):
    cfg = lipidflow.parse_config({"surface": {"shape": "sphere", "maxh": 0.45, "perturbation": [{"l": 2, "m": 0, "amplitude": 0.3}]},
                                  "model": {"name": "nsh", "rho": rho}, "solver": {"area_correction": ac},
                                  "time": {"dt": T / n, "t_end": T, "scheme": scheme}})
    sim = lipidflow.build_simulation(cfg); rec = []
    sim.add_callback(lambda s: rec.append([s.diagnostics[k] for k in ("U_H", "volume", "area")]), lipidflow.IterationInterval(n // 4))
    sim.run(); return np.array(rec)
ref = run("bdf2", 512)
for scheme in ("euler", "bdf2"):
    e = np.array([np.abs(run(scheme, n) - ref).max(axis=0) for n in (16, 32, 64, 128)])
    print(scheme, rho, "ac", ac, "\n", e, "\nEOC", np.log2(e[:-1] / e[1:]).round(2).tolist(), flush=True)
