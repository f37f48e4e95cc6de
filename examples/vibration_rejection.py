#!/usr/bin/env python3
"""Sec. IV, Fig. 10: rejection of carrier vibration by the acceleration feedforward.

The paper's scenario on the closed-loop FMU: el_K_p = 130, el_K_i = 1600, omega_el_0 = 0.2,
omega_el_ref = 0.2, carrier vibrating vertically, a_B_z(t) = 9.81 + 8 sin(2 pi (0.1 t + 0.495 t^2))
(0.1 -> 10 Hz in 10 s), for ff_mode 0 (off), 1 (eq 21), 2 (eq 20, low-passed derivative) and
3 (delay-compensating prediction). a_B_z is given on a fine communication grid (0.5 ms) and the
FMU sees it held over each communication step; the continuous-vibration figures are the model
crate's (`cargo run --release -q -p model --example paper`).

Table: RMS of the gyro rate error omega_el - 0.2 after 1 s and the attenuation against ff_mode 0
of the same variant, with the exact A, B (or those of --params), with A, B 10 % and 30 % too large,
and with computation_delay = true.

    .venv/bin/python examples/vibration_rejection.py [--out DIR] [--params identified_unbalance.json|.ssv]

Writes fig10_rate_error.png, attenuation_vs_frequency.png, vibration_rejection.{csv,txt}.
Fails unless ff_mode 1 attenuates >= 15 dB and the best mode >= 30 dB (exact or given A, B).
"""

from __future__ import annotations

import numpy as np

import _common as c

STOP = 10.0
SETTLE = 1.0  # s: RMS from here on
MODES = (0, 1, 2, 3)
MODE_NAMES = {0: "0: off", 1: "1: eq 21", 2: "2: eq 20, low-passed derivative", 3: "3: delay-compensating prediction"}
MIN_MODE1_DB = 15.0
MIN_BEST_DB = 30.0


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--params", type=c.Path, default=None,
                   help="ff_el_A/ff_el_B from a JSON or .ssv file (examples/identify_unbalance.py writes both); "
                        "default: the FMU's start values (the plant's true unbalance)")
    p.add_argument("--comm-step", type=float, default=0.0005, help="communication step [s] (default 0.0005)")
    p.add_argument("--window", type=float, default=0.5, help="window of the frequency-resolved attenuation [s]")
    args = p.parse_args(argv)
    out = c.out_dir(args)

    from fmpy import read_model_description, simulate_fmu
    fmu = c.fmu_file(args, "GimbalClosedLoop")
    md = read_model_description(fmu)
    sv = c.start_values(md)
    if args.params:
        given = c.load_params(args.params)
        c.check({"ff_el_A", "ff_el_B"} <= set(given), f"{args.params} lacks ff_el_A / ff_el_B: {given}")
        a0, b0 = float(given["ff_el_A"]), float(given["ff_el_B"])
        source = str(args.params)
    else:
        a0, b0 = sv["ff_el_A"], sv["ff_el_B"]
        source = "the FMU's start values"
    h = args.comm_step
    n = int(round(STOP / h))
    t = np.arange(n + 1) * h
    signals = c.input_signals(md, t, a_B_z=c.chirp(t, STOP), omega_el_ref=c.OMEGA_EL_REF)
    note = (f"a_B_z is given every {h * 1e3:g} ms and the FMU sees it held over each communication step; "
            "the continuous-vibration figures come from `cargo run --release -q -p model --example paper`.")
    print(f"paper scenario, ff_el_A = {a0:.6f} V, ff_el_B = {b0:.6f} V from {source}")
    print(note)

    base = "A, B from --params" if args.params else "exact A, B"
    variants = [(base, 1.0, False), ("A, B 10 % too large", 1.1, False),
                ("A, B 30 % too large", 1.3, False), ("one-sample computation delay", 1.0, True)]
    rows, traces = [], {}
    for label, scale, delay in variants:
        rms_off = None
        for mode in MODES:
            res = simulate_fmu(fmu, stop_time=STOP, output_interval=h, input=signals,
                               start_values=dict(c.PAPER_PARAMS, ff_mode=mode, ff_el_A=a0 * scale,
                                                 ff_el_B=b0 * scale, computation_delay=delay),
                               output=["omega_el", "theta", "u_ff_el"])
            err = res["omega_el"] - c.OMEGA_EL_REF
            rms = float(np.sqrt(np.mean(err[res["time"] >= SETTLE] ** 2)))
            if mode == 0:
                rms_off = rms
            db = 20 * np.log10(rms_off / rms)
            rows.append([label, mode, rms, db])
            traces[(label, mode)] = (res["time"], err)
            print(f"  {label:30s} ff_mode {mode}: RMS {rms:.3e} rad/s  {db:5.1f} dB")

    text = c.write_table(out / "vibration_rejection", ["variant", "ff_mode", "rms_rate_error_rad_s", "attenuation_dB"],
                         rows, fmt={"rms_rate_error_rad_s": "{:.3e}", "attenuation_dB": "{:.1f}"},
                         title=f"Paper scenario on GimbalClosedLoop.fmu, communication step {h * 1e3:g} ms, "
                               f"RMS of omega_el - 0.2 for t >= {SETTLE:g} s, attenuation against ff_mode 0 "
                               f"of the same variant; A, B from {source}.\nNote: {note}")
    print(text, end="")

    plt = c.pyplot()
    # Fig. 10: rate error for each mode (exact A, B).
    fig, axes = plt.subplots(4, 1, figsize=(8, 8.5), sharex=True, layout="constrained")
    exact = {r[1]: r for r in rows if r[0] == base}
    for ax, mode in zip(axes, MODES):
        tt, err = traces[(base, mode)]
        ax.plot(tt, err * 1e3, lw=0.6, color=f"C{mode}")
        lim = 1.25e3 * np.max(np.abs(err[tt >= SETTLE]))
        ax.set_ylim(-lim, lim)
        ax.set_ylabel("ω_el − 0.2 [mrad/s]")
        ax.set_title(f"ff_mode {MODE_NAMES[mode]}: RMS (t ≥ 1 s) {exact[mode][2]:.2e} rad/s"
                     + ("" if mode == 0 else f", {exact[mode][3]:.1f} dB below off"), fontsize=9)
    axes[-1].set_xlabel("time t [s]  (vibration 0.1 Hz at t = 0 → 10 Hz at t = 10 s)")
    top = axes[0].secondary_xaxis("top", functions=(lambda x: c.chirp_frequency(x, STOP),
                                                    lambda f: c.chirp_time(f, STOP)))
    top.set_xlabel("instantaneous vibration frequency [Hz]")
    fig.suptitle(f"Fig. 10: gyro rate error under 8 m/s² vertical chirp vibration (FMU, a_B_z held per {h * 1e3:g} ms)\n"
                 "y axes scaled to t ≥ 1 s: the start transient (currents start at 0) runs off scale", fontsize=10)
    c.save(fig, out / "fig10_rate_error.png")

    # Attenuation against the instantaneous chirp frequency, in windows.
    edges = np.arange(SETTLE, STOP + 1e-9, args.window)
    centres = 0.5 * (edges[:-1] + edges[1:])
    freq = c.chirp_frequency(centres, STOP)

    def window_rms(tt, err):
        return np.array([np.sqrt(np.mean(err[(tt >= lo) & (tt < hi)] ** 2)) for lo, hi in zip(edges[:-1], edges[1:])])

    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, height_ratios=[1, 1.6])
    off_w = window_rms(*traces[(base, 0)])
    ax0.semilogy(freq, off_w, "o-", ms=3, color="C0", label="ff_mode 0 (off)")
    for mode in MODES[1:]:
        ax0.semilogy(freq, window_rms(*traces[(base, mode)]), "o-", ms=3, color=f"C{mode}",
                     label=f"ff_mode {MODE_NAMES[mode]}")
    ax0.set_ylabel("RMS ω_el − 0.2 [rad/s]")
    ax0.set_title(f"Rate error in {args.window:g} s windows against the instantaneous vibration frequency", fontsize=10)
    ax0.legend(fontsize=7, ncol=2)
    for label, ls in ((base, "-"), ("A, B 30 % too large", ":"), ("one-sample computation delay", "--")):
        off_v = window_rms(*traces[(label, 0)])
        for mode in MODES[1:]:
            ax1.plot(freq, 20 * np.log10(off_v / window_rms(*traces[(label, mode)])), ls, marker="o", ms=2.5,
                     color=f"C{mode}", label=f"ff_mode {mode}, {label}")
    ax1.set_ylabel("attenuation against off [dB]")
    ax1.set_xlabel("instantaneous vibration frequency [Hz]")
    ax1.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.15), handlelength=3.5)
    c.save(fig, out / "attenuation_vs_frequency.png")

    best = max(MODES[1:], key=lambda m: exact[m][3])
    summary = {"comm_step": h, "A": a0, "B": b0, "base_variant": base,
               "table": [{"variant": r[0], "ff_mode": r[1], "rms": r[2], "attenuation_db": r[3]} for r in rows],
               "rms_off": exact[0][2], "mode1_db": exact[1][3], "mode2_db": exact[2][3], "mode3_db": exact[3][3],
               "best_mode": best, "best_db": exact[best][3]}
    print(f"vibration rejection at {h * 1e3:g} ms hold: off RMS {exact[0][2]:.3e} rad/s; ff_mode 1 {exact[1][3]:.1f} dB, "
          f"2 {exact[2][3]:.1f} dB, 3 {exact[3][3]:.1f} dB; best ff_mode {best}")
    c.check(exact[1][3] >= MIN_MODE1_DB, f"ff_mode 1 attenuates only {exact[1][3]:.1f} dB (need >= {MIN_MODE1_DB} dB)")
    c.check(exact[best][3] >= MIN_BEST_DB, f"the best mode attenuates only {exact[best][3]:.1f} dB (need >= {MIN_BEST_DB} dB)")
    return summary


if __name__ == "__main__":
    c.run_main(main)
