"""Is the Stokes l = 2 decay rate's distance from the linear theory (table (i) of time_accuracy_l2.md: 4.8 % at
amplitude 0.05, at maxh 0.2 and 0.15 alike) a space error or the amplitude? Fixed-τ BDF2 (τ = 0.005), maxh 0.2,
ρ = 0, amplitudes 0.05 and 0.01, three fit windows.

    cd validation && ../.venv/bin/python l2_amplitude.py
"""
import numpy as np

from time_accuracy import analytic_mode, fit_mode, mode_run

if __name__ == "__main__":
    for amp in (0.05, 0.01):
        rec, wall, R = mode_run("bdf2", 0.0, 0.005, 2.0, 0.02, maxh=0.2, amp=amp)
        s_ex = analytic_mode(2, R, 0.0)[0]
        for t0, t1 in ((0.3, 2.0), (0.1, 1.0), (0.05, 0.5)):
            sel = (rec[:, 0] >= t0) & (rec[:, 0] <= t1)
            s = fit_mode(rec[sel], 0.0, t0)[0]
            print(f"amplitude {amp:g}, fit on [{t0:g}, {t1:g}]: σ = {s:.4f}, theory {s_ex:.4f}, "
                  f"{(s - s_ex) / abs(s_ex):+.1%}", flush=True)
