#!/usr/bin/env python3
"""Fig. 7 left: the steady friction characteristic of the elevation joint, measured on the FMU.

For each joint rate v (both signs, log-spaced 1e-3 .. 2 rad/s) the closed-loop FMU holds
omega_el = v (omega_el_ref = v, omega_el_0 = v), with the carrier at rest and the unbalance
switched off (m_E = 0, m_A = 0), so that at steady state the motor torque balances friction
alone. T_fric_el is read once the rate has settled and compared with eq 13,
    T = T_c sgn v + (T_s - T_c) sgn v exp(-(v/omega_s)^2) + sigma_2 v,
evaluated from the FMU's own parameter start values (fmpy.read_model_description).

    .venv/bin/python examples/friction_curve.py [--out DIR] [--points N] [--seconds S]

Writes friction_curve.png and friction_curve.{csv,txt}; fails unless every rate agrees within 0.5 %.
"""

from __future__ import annotations

import numpy as np

import _common as c

TOLERANCE = 0.005  # relative, at every rate


def eq13(v, sv: dict):
    v = np.asarray(v, dtype=float)
    tc, ts, ws, s2 = sv["el_T_c"], sv["el_T_s"], sv["el_omega_s"], sv["el_sigma_2"]
    return tc * np.sign(v) + (ts - tc) * np.sign(v) * np.exp(-(v / ws) ** 2) + s2 * v


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--points", type=int, default=25, help="rates per sign (default 25)")
    p.add_argument("--seconds", type=float, default=8.0, help="simulated time per rate (default 8 s)")
    args = p.parse_args(argv)
    out = c.out_dir(args)

    from fmpy import read_model_description, simulate_fmu
    fmu = c.fmu_file(args, "GimbalClosedLoop")
    md = read_model_description(fmu)
    sv = c.start_values(md)
    print("eq 13 parameters from the FMU's start values: "
          + ", ".join(f"{k} = {sv[k]:g}" for k in ("el_T_c", "el_T_s", "el_omega_s", "el_sigma_2")))

    mags = np.logspace(-3, np.log10(2.0), args.points)
    rates = np.concatenate([-mags[::-1], mags])
    h = 0.005
    rows, measured, rate_err = [], [], []
    for v in rates:
        res = simulate_fmu(fmu, stop_time=args.seconds, output_interval=h,
                           start_values=dict(c.PAPER_PARAMS, omega_el_0=v, omega_el_ref=v, m_E=0.0, m_A=0.0),
                           output=["omega_el", "T_fric_el"])
        last = res["time"] >= args.seconds - 1.0  # the last second: settled
        t_fmu = float(np.mean(res["T_fric_el"][last]))
        spread = float(np.ptp(res["T_fric_el"][last]))
        w_err = float(np.max(np.abs(res["omega_el"][last] - v)))
        t_ref = float(eq13(v, sv))
        rel = (t_fmu - t_ref) / abs(t_ref)
        measured.append(t_fmu)
        rate_err.append(w_err)
        rows.append([v, t_fmu, t_ref, rel, spread, w_err])

    measured = np.array(measured)
    rel_err = np.array([r[3] for r in rows])
    worst = int(np.argmax(np.abs(rel_err)))
    c.write_table(out / "friction_curve",
                  ["v_rad_s", "T_fric_el_fmu_Nm", "T_eq13_Nm", "rel_error", "T_ptp_last_1s_Nm",
                   "max_abs_rate_error_last_1s_rad_s"], rows,
                  fmt={"v_rad_s": "{:+.4e}", "T_fric_el_fmu_Nm": "{:+.6f}", "T_eq13_Nm": "{:+.6f}",
                       "rel_error": "{:+.2e}", "T_ptp_last_1s_Nm": "{:.1e}",
                       "max_abs_rate_error_last_1s_rad_s": "{:.1e}"},
                  title="Steady friction T_fric_el of the closed-loop FMU held at omega_el = v vs eq 13")

    plt = c.pyplot()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, height_ratios=[3, 1.3])
    vv = np.logspace(-3.3, np.log10(2), 400)
    ax.plot(vv, eq13(vv, sv), "-", color="C3", lw=1.2, label="eq 13 (FMU parameter start values)")
    ax.plot(-vv, eq13(-vv, sv), "-", color="C3", lw=1.2)
    ax.plot(rates, measured, "o", ms=4, mfc="none", color="C0",
            label="FMU: T_fric_el at constant rate (closed loop, m_E = m_A = 0)")
    ax.set_xscale("symlog", linthresh=1e-3, linscale=0.5)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_ylabel("friction torque T_f [N·m]")
    ax.set_title("Fig. 7 left: steady LuGre friction of the elevation joint")
    ax.legend(loc="upper left", fontsize=8)
    floor = 1e-17
    for sel in (rates < 0, rates > 0):
        ax2.plot(rates[sel], np.maximum(np.abs(rel_err[sel]), floor), "o-", ms=3, color="C0")
    ax2.axhline(TOLERANCE, color="C3", ls="--", lw=1, label="0.5 % tolerance")
    ax2.set_yscale("log")
    ax2.set_ylim(floor / 2, 1e-1)
    ax2.set_ylabel("|FMU − eq 13| / |eq 13|")
    ax2.set_xlabel("joint rate v [rad/s] (symmetric log scale, linear within ±1e-3)")
    ax2.legend(loc="center", fontsize=8)
    c.save(fig, out / "friction_curve.png")

    summary = {"rates": len(rates), "max_rel_error": float(np.max(np.abs(rel_err))),
               "worst_rate": float(rates[worst]), "max_rate_error": float(np.max(rate_err)),
               "T_at_1e-3": float(measured[len(mags)]), "T_at_2": float(measured[-1])}
    print(f"friction curve: {len(rates)} rates in ±[1e-3, 2] rad/s; largest |FMU - eq 13| / |eq 13| = "
          f"{summary['max_rel_error']:.2e} (at v = {summary['worst_rate']:+.3g} rad/s); "
          f"largest rate error in the last second {summary['max_rate_error']:.1e} rad/s")
    rel_rate = np.array(rate_err) / np.abs(rates)
    c.check(np.all(rel_rate <= 1e-3),
            f"the rate has not settled at v = {rates[int(np.argmax(rel_rate))]:+.3g} rad/s "
            f"(error {np.max(rel_rate):.1%} of v in the last second): increase --seconds")
    c.check(summary["max_rel_error"] <= TOLERANCE,
            f"FMU friction differs from eq 13 by {summary['max_rel_error']:.2%} at v = {summary['worst_rate']:+.3g} "
            f"rad/s (tolerance {TOLERANCE:.1%}); see {out / 'friction_curve.txt'}")
    return summary


if __name__ == "__main__":
    c.run_main(main)
