"""What one run reports, from the outputs read at every communication point t_k.

- rms_err_el, peak_err_el (rms_err_az, peak_err_az): RMS and largest |omega - omega_ref| of the
  gyro rate error of the elevation (azimuth) axis over the points with t_k >= settle, i.e. after
  the start transient (the paper's Sec. IV takes its RMS after 1 s);
- peak_u_el, peak_u_az: largest |u| the motor received over the whole run [V];
- sat_time_el, sat_time_az: time at the voltage limit |u| = u_max [s], counted per
  communication step from u after the step (the last sample of the step: exact when the step
  equals T_sample, otherwise the samples of a step count as one);
- attenuation_db = 20 log10(rms_err_el of the feedforward-off reference / rms_err_el), computed
  when the results are written (results.py), since it needs two runs.
"""

from __future__ import annotations

import numpy as np

# Columns of the output trace the runner records, in this order.
TRACE = ("omega_el", "omega_az", "u_el", "u_az")
COLUMNS = ("rms_err_el", "peak_err_el", "rms_err_az", "peak_err_az",
           "peak_u_el", "peak_u_az", "sat_time_el", "sat_time_az")
# |u| >= u_max (1 - SAT_REL) counts as saturated: the FMU clamps to u_max exactly; this only
# absorbs the rounding of a voltage that reached the limit by the sum u_fb + u_ff.
SAT_REL = 1e-12


def run_metrics(t: np.ndarray, trace: np.ndarray, ref_el: float, ref_az: float, settle: float,
                u_max: float, step: float) -> dict:
    """Metrics of one run; trace[k] holds TRACE at t[k] (row 0: after initialization)."""
    after = t >= settle - 1e-9 * step
    e_el = trace[after, 0] - ref_el
    e_az = trace[after, 1] - ref_az
    u = np.abs(trace[1:, 2:4])
    sat = (u >= u_max * (1.0 - SAT_REL)).sum(axis=0) * step
    return {
        "rms_err_el": float(np.sqrt(np.mean(e_el ** 2))),
        "peak_err_el": float(np.max(np.abs(e_el))),
        "rms_err_az": float(np.sqrt(np.mean(e_az ** 2))),
        "peak_err_az": float(np.max(np.abs(e_az))),
        "peak_u_el": float(np.max(np.abs(trace[:, 2]))),
        "peak_u_az": float(np.max(np.abs(trace[:, 3]))),
        "sat_time_el": float(sat[0]),
        "sat_time_az": float(sat[1]),
    }


def attenuation_db(rms_reference: float, rms: float) -> float:
    """20 log10(reference / run): how far below the feedforward-off run's rate error this run is."""
    if not (rms_reference > 0 and rms > 0):
        return float("nan")
    return float(20.0 * np.log10(rms_reference / rms))
