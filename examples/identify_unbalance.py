#!/usr/bin/env python3
"""Sec. II-D, Figs. 3, 7 right, 8: identify the elevation unbalance from a constant-rate run.

1. Carrier at rest, the closed-loop FMU holds omega_el = 0.2 rad/s for several turns with the
   feedforward off (ff_mode 0, the paper's gains el_K_p = 130, el_K_i = 1600).
2. Least-squares fit of eq 17, u = A sin(theta) + B cos(theta) + C, to the voltage samples u_k
   and the encoder angle theta(t_k) the controller read for them (the first 2 s are skipped).
3. The same run with the identified feedforward applied (ff_mode 1, ff_el_A/B = fitted): the
   feedback voltage u_fb_el is left with friction only (Fig. 8 right).
4. The result is written as JSON and as an SSP 1.0 parameter values file (.ssv), which is read
   back with fmpy.ssp.ssd.read_ssv (schema-validated) and used as start values of the
   closed-loop and the controller FMU.

    .venv/bin/python examples/identify_unbalance.py [--out DIR] [--turns N]

Writes fig3_8_voltage.png, fig7_right_fit.png, identified_unbalance.{json,ssv}, identify_unbalance.txt.
Fails unless A, B are within 1 % of the plant's true values and u_fb_el's peak-to-peak drops by > 90 %.
"""

from __future__ import annotations

import json

import numpy as np

import _common as c

H = 0.005          # communication step = T_sample: one output row per controller sample
SKIP = 2.0         # s of start transient left out of the fit
FIT_TOL = 0.01     # relative, A and B
FLATTEN = 0.90     # required drop of the peak-to-peak of u_fb_el


def run(fmu, seconds, **start):
    from fmpy import simulate_fmu
    sv = dict(c.PAPER_PARAMS, omega_el_ref=c.OMEGA_EL_REF, **start)
    return simulate_fmu(fmu, stop_time=seconds, output_interval=H, start_values=sv,
                        output=["theta", "omega_el", "u_el", "u_fb_el", "u_ff_el"])


def samples(res):
    """(t_k, theta(t_k), u_k, u_fb_k, u_ff_k): after doStep(t_k, h) the voltage outputs show the
    sample taken at t_k, computed from the encoder angle at t_k (the previous output row)."""
    return (res["time"][:-1], res["theta"][:-1], res["u_el"][1:], res["u_fb_el"][1:], res["u_ff_el"][1:])


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--turns", type=float, default=3.0, help="elevation turns at 0.2 rad/s (default 3)")
    args = p.parse_args(argv)
    out = c.out_dir(args)

    from fmpy import read_model_description, simulate_fmu
    fmu = c.fmu_file(args, "GimbalClosedLoop")
    ctrl_fmu = c.fmu_file(args, "GimbalController")
    sv = c.start_values(read_model_description(fmu))
    a_true, b_true = c.true_unbalance(sv)
    seconds = args.turns * 2 * np.pi / c.OMEGA_EL_REF
    print(f"constant-rate run: omega_el_ref = {c.OMEGA_EL_REF} rad/s for {seconds:.1f} s ({args.turns:g} turns), "
          "carrier at rest, ff_mode 0")

    # 1-2: identification run and eq 17 fit.
    off = run(fmu, seconds, ff_mode=0)
    t, th, u, u_fb, _ = samples(off)
    sel = t >= SKIP
    X = np.column_stack([np.sin(th[sel]), np.cos(th[sel]), np.ones(sel.sum())])
    (a_fit, b_fit, c_fit), *_ = np.linalg.lstsq(X, u[sel], rcond=None)
    resid = u[sel] - X @ [a_fit, b_fit, c_fit]
    err_a, err_b = (a_fit - a_true) / a_true, (b_fit - b_true) / b_true
    v = c.OMEGA_EL_REF
    c_expect = (sv["el_R"] / sv["el_k_t"]) * (sv["el_T_c"] + (sv["el_T_s"] - sv["el_T_c"]) * np.exp(-(v / sv["el_omega_s"]) ** 2)
                                               + sv["el_sigma_2"] * v) + sv["el_k_e"] * v

    # 3: the identified feedforward applied.
    on = run(fmu, seconds, ff_mode=1, ff_el_A=a_fit, ff_el_B=b_fit)
    t1, th1, u1, u_fb1, u_ff1 = samples(on)
    ptp_off = float(np.ptp(u_fb[sel]))
    ptp_on = float(np.ptp(u_fb1[t1 >= SKIP]))
    drop = 1 - ptp_on / ptp_off

    # 4: parameter files, read back and used as start values.
    params = {"ff_el_A": float(a_fit), "ff_el_B": float(b_fit)}
    (out / "identified_unbalance.json").write_text(json.dumps(
        {"parameters": params, "C": float(c_fit), "units": {"ff_el_A": "V", "ff_el_B": "V", "C": "V"},
         "note": "eq 17 fit u = A sin(theta) + B cos(theta) + C of a constant-rate run at "
                 f"{c.OMEGA_EL_REF} rad/s; 'parameters' are start values of GimbalController and "
                 "GimbalClosedLoop (set ff_mode = 1 to apply them)"}, indent=2) + "\n")
    ssv = out / "identified_unbalance.ssv"
    c.write_ssv(ssv, params, "identified_unbalance",
                comment=f"eq 17 fit of a constant-rate run; C = {c_fit:.6g} V (friction + back-EMF, not a parameter)")
    print(f"wrote {out / 'identified_unbalance.json'}, {ssv}")
    from_ssv = c.read_ssv(ssv)
    c.check(from_ssv == params, f"{ssv} reads back as {from_ssv}, expected {params}")
    on_ssv = run(fmu, seconds, ff_mode=1, **from_ssv)
    same = float(np.max(np.abs(on_ssv["u_fb_el"] - on["u_fb_el"])))
    theta_c = 0.7
    ctrl = simulate_fmu(ctrl_fmu, stop_time=0.05, output_interval=H,
                        start_values=dict(from_ssv, ff_mode=1, theta=theta_c, a_B_z=sv["g"]),
                        output=["u_ff_el"])
    ctrl_ff = float(ctrl["u_ff_el"][-1])
    ctrl_expect = a_fit * np.sin(theta_c) + b_fit * np.cos(theta_c)

    lines = [
        "Eq 17 fit of the closed-loop FMU at omega_el = 0.2 rad/s, carrier at rest (ff_mode 0)",
        f"  samples used         {int(sel.sum())} (t >= {SKIP} s, {args.turns:g} turns)",
        f"  A = {a_fit:.6f} V    true m_E g r_Ez R/k_t = {a_true:.6f} V   error {err_a:+.2e}",
        f"  B = {b_fit:.6f} V    true m_E g r_Ex R/k_t = {b_true:.6f} V   error {err_b:+.2e}",
        f"  C = {c_fit:.6f} V    (R/k_t) T_f(0.2) + k_e 0.2 = {c_expect:.6f} V",
        f"  fit residual RMS     {np.sqrt(np.mean(resid ** 2)):.2e} V",
        "Identified feedforward applied (ff_mode 1, ff_el_A/B = fitted)",
        f"  peak-to-peak of u_fb_el: {ptp_off:.4f} V off -> {ptp_on:.2e} V on ({drop:.2%} drop)",
        f"Start values from {ssv.name} (fmpy.ssp.ssd.read_ssv, schema-validated): {from_ssv}",
        f"  closed loop with them: max |u_fb_el - run with the fitted values| = {same:.1e} V",
        f"  controller FMU with them, theta = {theta_c}, carrier at rest: u_ff_el = {ctrl_ff:.6f} V "
        f"(A sin + B cos = {ctrl_expect:.6f} V)",
    ]
    text = "\n".join(lines) + "\n"
    (out / "identify_unbalance.txt").write_text(text)
    print(text, end="")

    plt = c.pyplot()
    # Fig. 7 right: u over theta with the fit.
    fig, ax = plt.subplots(figsize=(7, 4))
    thw = np.mod(th[sel], 2 * np.pi)
    ax.plot(thw, u[sel], ".", ms=1.5, color="C0", label=f"u_el samples ({args.turns:g} turns, ff off)")
    g = np.linspace(0, 2 * np.pi, 400)
    ax.plot(g, a_fit * np.sin(g) + b_fit * np.cos(g) + c_fit, "-", color="C3", lw=1.2,
            label=f"eq 17 fit: A = {a_fit:.4f} V, B = {b_fit:.4f} V, C = {c_fit:.4f} V")
    ax.set_xlabel("elevation angle θ mod 2π [rad]")
    ax.set_ylabel("control voltage u_el [V]")
    ax.set_title("Fig. 7 right: static unbalance identification at ω_el = 0.2 rad/s")
    ax.legend(loc="upper right", fontsize=8)
    c.save(fig, out / "fig7_right_fit.png")

    # Figs. 3 and 8: voltages over time, feedforward computed but not applied / applied.
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    ff_would = a_fit * np.sin(th) + b_fit * np.cos(th)
    a0.plot(t, u_fb, color="C0", lw=1, label="u_fb_el = u_el (feedback)")
    a0.plot(t, ff_would, color="C3", lw=1, ls="--", label="identified feedforward (not applied)")
    a0.set_title("Figs. 3, 8 left: feedforward off (ff_mode 0)")
    a1.plot(t1, u_fb1, color="C0", lw=1, label="u_fb_el (feedback)")
    a1.plot(t1, u_ff1, color="C3", lw=1, label="u_ff_el (feedforward, applied)")
    a1.plot(t1, u1, color="k", lw=0.8, alpha=0.6, label="u_el = u_fb_el + u_ff_el")
    a1.set_title(f"Fig. 8 right: identified feedforward on (ff_mode 1); \nu_fb_el peak-to-peak −{drop:.2%}")
    for a in (a0, a1):
        a.set_xlabel("time t [s]")
        a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8)
    a0.set_ylabel("voltage [V]")
    c.save(fig, out / "fig3_8_voltage.png")

    summary = {"A": float(a_fit), "B": float(b_fit), "C": float(c_fit), "A_true": a_true, "B_true": b_true,
               "A_rel_error": float(err_a), "B_rel_error": float(err_b), "ptp_off": ptp_off, "ptp_on": ptp_on,
               "ptp_drop": float(drop), "ssv_params": from_ssv, "ssv_rerun_diff": same,
               "controller_u_ff_el": ctrl_ff, "controller_u_ff_el_expected": float(ctrl_expect),
               "json": str(out / "identified_unbalance.json"), "ssv": str(ssv)}
    c.check(abs(err_a) <= FIT_TOL and abs(err_b) <= FIT_TOL,
            f"fit A = {a_fit:.5f}, B = {b_fit:.5f} V misses the plant's A = {a_true:.5f}, B = {b_true:.5f} V "
            f"by more than {FIT_TOL:.0%}")
    c.check(drop > FLATTEN, f"feedforward flattens u_fb_el by only {drop:.1%} (need > {FLATTEN:.0%})")
    c.check(same == 0.0, f"the run with start values from {ssv.name} differs by {same:.2e} V")
    c.check(abs(ctrl_ff - ctrl_expect) <= 1e-9 * max(1.0, abs(ctrl_expect)),
            f"controller FMU with {ssv.name}: u_ff_el = {ctrl_ff} V, expected {ctrl_expect} V")
    return summary


if __name__ == "__main__":
    c.run_main(main)
