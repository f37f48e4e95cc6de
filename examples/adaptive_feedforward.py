#!/usr/bin/env python3
"""The adaptive unbalance feedforward and the azimuth feedforward, through the FMU.

Elevation: the paper's Sec. IV scenario on the closed-loop FMU (el_K_p = 130, el_K_i = 1600,
omega_el_ref = 0.2, vertical chirp 8 m/s2 0.1 -> 10 Hz, a_B_z given every 0.5 ms) for ff_mode
1, 2, 3: with the exact coefficients and adaptation off, and with ff_adapt = true from A, B 30 %
too large and from A = B = 0. The rejection is the RMS of omega_el - 0.2 over t in [5, 10] s
against ff_mode 0.

Azimuth: a lateral chirp (a_B_y, same law), the azimuth turning at 0.2 rad/s, the elevation
gimbal's centre of mass off in all three directions (r_E = (1, 1, 2) mm) and the elevation held
at several angles; ff_mode 3 with ff_adapt from zero coefficients against no feedforward.

    .venv/bin/python examples/adaptive_feedforward.py [--out DIR]

Writes adaptive_convergence.png, adaptive_azimuth.png, adaptive_feedforward.{csv,txt}.
Fails unless every adapted elevation run is within 1 dB of the same mode's exact-coefficient
run and every azimuth case rejects >= 20 dB.
"""

from __future__ import annotations

import numpy as np

import _common as c

STOP = 10.0
H = 0.0005
WINDOW = 5.0  # s: the rejection is measured over [WINDOW, STOP]
MODES = (1, 2, 3)
STARTS = {"exact": None, "+30 %": 1.3, "zero": 0.0}
AZ_THETAS = (-0.6, 0.0, 0.5, 1.2)
AZ_PARAMS = {"omega_az_0": 0.2, "r_E_y": 1e-3}  # r_E = (1, 1, 2) mm with the defaults' x, z
MAX_SHORTFALL_DB = 1.0
MIN_AZIMUTH_DB = 20.0
ESTIMATES = ["ff_el_A_hat", "ff_el_B_hat", "ff_az_P_x0_hat", "ff_az_P_xc_hat", "ff_az_P_xs_hat",
             "ff_az_P_y_hat"]


def true_azimuth(sv: dict) -> dict:
    """The azimuth coefficients the plant implies (eq 7 in volts of the azimuth drive)."""
    s = sv["g"] * sv["az_R"] / sv["az_k_t"]
    r_e = (sv["r_E_x"], AZ_PARAMS["r_E_y"], sv["r_E_z"])
    return {"ff_az_P_x0_hat": s * sv["m_A"] * sv["r_A_x"], "ff_az_P_xc_hat": s * sv["m_E"] * r_e[0],
            "ff_az_P_xs_hat": s * sv["m_E"] * r_e[2],
            "ff_az_P_y_hat": s * (sv["m_A"] * sv["r_A_y"] + sv["m_E"] * r_e[1])}


def p_x(v: dict, theta: float):
    """p_x(theta) = P_x0 + P_xc cos(theta) + P_xs sin(theta): at a fixed elevation angle only it
    and P_y act (eq 7), so those are what the azimuth estimates converge to."""
    return v["ff_az_P_x0_hat"] + v["ff_az_P_xc_hat"] * np.cos(theta) + v["ff_az_P_xs_hat"] * np.sin(theta)


def main(argv=None) -> dict:
    args = c.arg_parser(__doc__.splitlines()[0]).parse_args(argv)
    out = c.out_dir(args)

    from fmpy import read_model_description, simulate_fmu
    fmu = c.fmu_file(args, "GimbalClosedLoop")
    md = read_model_description(fmu)
    sv = c.start_values(md)
    c.check("ff_adapt" in sv, f"{fmu} has no ff_adapt parameter: rebuild the FMUs (`cargo run --release -p build-fmu`)")
    a, b = sv["ff_el_A"], sv["ff_el_B"]
    n = int(round(STOP / H))
    t = np.arange(n + 1) * H
    chirp = c.chirp(t, STOP, offset=0.0)

    def run(axis: str, start: dict):
        if axis == "el":
            signals = c.input_signals(md, t, a_B_z=9.81 + chirp, omega_el_ref=c.OMEGA_EL_REF)
            start = dict(c.PAPER_PARAMS, **start)
        else:
            signals = c.input_signals(md, t, a_B_y=chirp, omega_az_ref=0.2)
            start = dict(AZ_PARAMS, **start)
        res = simulate_fmu(fmu, stop_time=STOP, output_interval=H, input=signals, start_values=start,
                           output=[f"omega_{axis}"] + ESTIMATES)
        err = res[f"omega_{axis}"] - 0.2
        return float(np.sqrt(np.mean(err[res["time"] >= WINDOW] ** 2))), res

    def db(off, rms):
        return float(20.0 * np.log10(off / rms))

    rows, key, traces = [], {}, {}
    el_off, res_off = run("el", {"ff_mode": 0})
    traces["off"] = res_off
    for mode in MODES:
        exact_db = None
        for label, scale in STARTS.items():
            start = {"ff_mode": mode}
            if scale is not None:
                start.update(ff_adapt=True, ff_el_A=a * scale, ff_el_B=b * scale)
            rms, res = run("el", start)
            d = db(el_off, rms)
            exact_db = d if scale is None else exact_db
            rows.append(["elevation", f"mode {mode}", label, "off" if scale is None else "on", rms, d,
                         res["ff_el_A_hat"][-1], res["ff_el_B_hat"][-1]])
            key[f"el_mode{mode}_{label}_db"] = d
            traces[(mode, label)] = res
            print(f"elevation mode {mode}, {label:>6}: {d:6.2f} dB  A^ = {res['ff_el_A_hat'][-1]:.4f} "
                  f"B^ = {res['ff_el_B_hat'][-1]:.4f} (plant {a:.4f}, {b:.4f})")
            if scale is not None:
                c.check(d > exact_db - MAX_SHORTFALL_DB,
                        f"mode {mode} from {label}: {d:.2f} dB, more than {MAX_SHORTFALL_DB} dB short of "
                        f"the exact coefficients' {exact_db:.2f} dB")
    key["el_worst_shortfall_db"] = max(key[f"el_mode{m}_exact_db"] - key[f"el_mode{m}_{s}_db"]
                                       for m in MODES for s in ("+30 %", "zero"))
    key["el_A_hat_zero_mode1"] = float(traces[(1, "zero")]["ff_el_A_hat"][-1])
    key["el_B_hat_zero_mode1"] = float(traces[(1, "zero")]["ff_el_B_hat"][-1])
    key["el_A"], key["el_B"] = a, b

    truth = true_azimuth(sv)
    az = {}
    for theta in AZ_THETAS:
        off, _ = run("az", {"theta_0": theta, "ff_mode": 0})
        rms, res = run("az", {"theta_0": theta, "ff_mode": 3, "ff_adapt": True})
        d = db(off, rms)
        az[theta] = (off, rms, d, res)
        final = {n: res[n][-1] for n in ESTIMATES}
        rows.append(["azimuth", "mode 3", f"zero, theta {theta}", "on", rms, d, p_x(final, theta),
                     final["ff_az_P_y_hat"]])
        key[f"az_theta{theta}_p_x_error"] = float(abs(p_x(final, theta) / p_x(truth, theta) - 1.0))
        key[f"az_theta{theta}_P_y_error"] = float(abs(final["ff_az_P_y_hat"] / truth["ff_az_P_y_hat"] - 1.0))
        key[f"az_theta{theta}_db"] = d
        print(f"azimuth theta {theta:5.2f}: {d:6.2f} dB, estimates "
              + ", ".join(f"{n[6:-4]} {res[n][-1]:.4f} ({truth[n]:.4f})" for n in ESTIMATES[2:]))
        c.check(d >= MIN_AZIMUTH_DB, f"azimuth at theta {theta}: {d:.2f} dB < {MIN_AZIMUTH_DB} dB")
    key["az_min_db"] = min(v[2] for v in az.values())

    header = ["axis", "mode", "start", "ff_adapt", "RMS rate error [5,10] s (rad/s)", "rejection (dB)",
              "final A^ or p_x(theta)^ (V)", "final B^ or P_y^ (V)"]
    c.write_table(out / "adaptive_feedforward", header, rows,
                  fmt=dict(zip(header[4:], ("{:.4e}", "{:.2f}", "{:.4f}", "{:.4f}"))))

    plt = c.pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 5.6), sharex=True)
    for mode, ls in ((1, "-"), (3, "--")):
        for label, colour in (("+30 %", "C1"), ("zero", "C2")):
            res = traces[(mode, label)]
            ax1.plot(res["time"], res["ff_el_A_hat"], ls, color=colour, lw=1,
                     label=f"A^, mode {mode}, from {label}")
            ax1.plot(res["time"], res["ff_el_B_hat"], ls, color=colour, lw=1, alpha=0.5)
    ax1.axhline(a, color="k", lw=0.8, ls=":", label=f"plant A = {a:.3f} V")
    ax1.axhline(b, color="0.4", lw=0.8, ls=":", label=f"plant B = {b:.3f} V (the lower curves)")
    ax1.set_ylabel("estimate (V)")
    ax1.legend(fontsize=7, ncol=2, loc="lower right")
    ax1.set_title("ff_adapt on the paper's chirp (closed-loop FMU, a_B_z every 0.5 ms)")
    for name, res, colour in (("ff_mode 0", traces["off"], "0.6"),
                              ("mode 1 adapting from zero", traces[(1, "zero")], "C2"),
                              ("mode 1, exact A, B", traces[(1, "exact")], "k")):
        ax2.plot(res["time"], res["omega_el"] - 0.2, color=colour, lw=0.6, label=name)
    ax2.set_ylabel("omega_el - 0.2 (rad/s)")
    ax2.set_xlabel("time (s)")
    ax2.legend(fontsize=7, loc="upper left")
    c.save(fig, out / "adaptive_convergence.png")

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(8, 3.2), gridspec_kw={"wspace": 0.35})
    thetas = list(az)
    ax1.bar([f"{th:g}" for th in thetas], [az[th][2] for th in thetas], color="C0")
    ax1.axhline(MIN_AZIMUTH_DB, color="C3", lw=0.8, ls="--", label="goal 20 dB")
    ax1.set_xlabel("elevation angle theta (rad)")
    ax1.set_ylabel("azimuth rejection [5, 10] s (dB)")
    ax1.legend(fontsize=7)
    theta = thetas[-1]
    res = az[theta][3]
    for name, est, true, colour in (("p_x(theta)^", p_x(res, theta), p_x(truth, theta), "C0"),
                                    ("ff_az_P_y_hat", res["ff_az_P_y_hat"], truth["ff_az_P_y_hat"], "C1")):
        ax2.plot(res["time"], est, color=colour, lw=1, label=name)
        ax2.axhline(true, color=colour, lw=0.6, ls=":")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel(f"estimate, theta = {theta} (V)")
    ax2.set_title("dotted: the plant's", fontsize=8)
    ax2.legend(fontsize=7)
    fig.suptitle("Azimuth feedforward learned from zero (mode 3, lateral chirp, r_E = (1, 1, 2) mm)")
    c.save(fig, out / "adaptive_azimuth.png")
    return key


if __name__ == "__main__":
    c.run_main(main)
