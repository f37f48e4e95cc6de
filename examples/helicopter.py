#!/usr/bin/env python3
"""The closed loop under a hovering helicopter: LOS inertial rates with feedforward off and on.

GimbalClosedLoop.fmu in aircraft mode (carrier_frame = 1), the sight under the nose: mount 2.5 m
forward of and 0.8 m below the aircraft's reference point, hanging (mount_roll = pi: the azimuth
axis along the body's z, the base upside down). The flight is synthetic but kinematically consistent:

- attitude (roll phi, pitch th, yaw psi) wanders as a sum of sines in 0.1-2 Hz (a few degrees at
  the lowest frequencies, a tenth of a degree at 2 Hz); the body rates p, q, r and their
  derivatives follow analytically from the Euler angles and their derivatives;
- the reference point holds its position (a hover), so the specific force there is gravity
  alone, rotated into the body axes: f = -g_body = g (sin th, -sin phi cos th, -cos phi cos th);
- the main rotor (4 blades, 5.3 Hz) shakes the mount at 4 per rev, 21.2 Hz: 0.3 g vertical,
  0.1 g fore-aft, 0.05 g lateral, as mount_f_* in base axes.

The FMU turns these into the base's motion (lever arm, dw x r, w x (w x r)), so the unbalance
torque (eq 6) sees the rotor's vibration, the attitude's gravity and the lever-arm
accelerations. The runs: ff_mode 0 (off) and ff_mode 3 (the feedforward that cancels the
unbalance torque where the held voltage acts), plus two references: the same flight with no
unbalance (r_E = 0: what no feedforward can remove), and an analytic check of the 4-per-rev
line: rotor vibration alone, friction off, where the elevation's rate error at 21.2 Hz must be
the linear loop's, omega = T / (J s + k_t (k_e + K(s) ZOH(s)) / (L s + R)), with
T = m_E r_Ex a_z (eq 6 at theta = 0) and K the sampled PI.

    .venv/bin/python examples/helicopter.py [--out DIR] [--stop 6]

A last run flies the feedforward-on case with rigid_body = true (the two-body gimbal: the
gyroscopic coupling and the base's angular acceleration, README): helicopter_rigid_body.png sets
its LOS rates beside the per-axis model's, and the run fails unless the two stay within 20 % of
each other in RMS (the loop holds either plant) while differing (the coupling acts).

Runs with the gyros on the payload (gyro_placement = 1: the azimuth loop regulates the
cross-elevation rate, its voltage scaled by 1/cos(theta)) against the azimuth frame's: a gyro on
the azimuth frame misses the sin(theta) (R_B^A w_B)_x that the roll puts on the line of sight,
which grows with the look angle below the horizon. Looking 0.6 rad down the payload's gyros must
lower omega_los_xel's RMS at least 2x, and so at the level look without the azimuth's friction;
at the level look with friction the azimuth's stick-slip dominates (both about equal).

Writes helicopter_los_rates.png, helicopter_rigid_body.png and helicopter.{csv,txt}. Fails unless the 21.2 Hz rate error
alone agrees with the linear loop within 5 % (in the hover, with friction sliding, 20 %), the
feedforward lowers that line at least 5-fold, the RMS elevation LOS rate with it on is the
balanced plant's within 2 %, and the improvement lies between the 4-per-rev share alone
(sqrt(1 + line^2 / 2 / RMS_balanced^2), the line as measured) and the whole unbalance's (RMS_off / RMS_balanced).
The attitude wander's friction and back-EMF, which no feedforward of the unbalance removes,
dominate the RMS. The third panel is the bus power P_bus (28 V bus, drive_efficiency 0.9): the run
also fails unless E_bus grows over the window by the trapezoid of P_bus within 1 % and P_bus is the
contract's sum over the axes of u i / eta (u i eta when braking) plus P_idle.
"""

from __future__ import annotations

import numpy as np

import _common as c

H = 0.0005  # s: the inputs' grid (the FMU holds them over each communication step)
SETTLE = 1.0  # s: RMS from here on
MIN_XEL_DROP = 2.0  # the payload's gyros against the azimuth frame's, on omega_los_xel (issue 29)
DOWN = 0.6  # rad: the look angle below the horizon of the gyro comparison
FF_ON = 3  # delay compensation: cancels the unbalance torque where the held voltage acts (README)
# A turret hanging under the nose: base z_B up where the body z points down (mount_roll = pi).
MOUNT = {"mount_x": 2.5, "mount_y": 0.0, "mount_z": 0.8, "mount_roll": np.pi, "mount_pitch": 0.0, "mount_yaw": 0.0}
THETA_0 = 0.0  # rad: the sight looking forward, level
ROTOR_HZ = 5.3
BLADES = 4
VIBRATION_G = (0.1, 0.05, 0.3)  # 4-per-rev amplitude at the mount along x_B, y_B, z_B [g]
# Attitude wander: (frequency [Hz], amplitude [deg], phase [rad]) per Euler angle.
WANDER = {
    "phi": [(0.13, 2.5, 0.3), (0.45, 0.8, 1.9), (1.1, 0.25, 4.0), (1.9, 0.08, 2.2)],
    "th": [(0.1, 2.0, 2.6), (0.37, 0.9, 0.7), (0.9, 0.3, 5.1), (1.7, 0.1, 3.3)],
    "psi": [(0.11, 3.0, 1.2), (0.52, 0.6, 3.9), (1.3, 0.15, 0.4)],
}
# Figure panels: (output, unit scale, y label, legend statistic). Another output of the FMU is one
# more line here.
PANELS = [
    ("omega_los_el", 1e3, "ω_LOS,el [mrad/s]", "rms"),
    ("omega_los_xel", 1e3, "ω_LOS,xel [mrad/s]", "rms"),
    ("P_bus", 1.0, "P_bus [W]", "mean"),
]
LINE_TOLERANCE = 0.05  # the 4-per-rev line alone against the linear loop
RESIDUAL_TOLERANCE = 0.02  # feedforward on against the plant without unbalance
FULL_LINE_TOLERANCE = 0.2  # the same in the hover, where friction slides with the wander
MIN_LINE_DROP = 5.0  # the 4-per-rev line, feedforward off over on
RIGID_TOLERANCE = 0.2  # RMS LOS rates, two-body plant against per-axis, feedforward on


def euler(t):
    """Euler angles and their first two derivatives, each (phi, th, psi) arrays."""
    out = []
    for name in ("phi", "th", "psi"):
        a = d = dd = 0.0
        for f, amp_deg, ph in WANDER[name]:
            w, amp = 2 * np.pi * f, np.radians(amp_deg)
            a = a + amp * np.sin(w * t + ph)
            d = d + amp * w * np.cos(w * t + ph)
            dd = dd - amp * w * w * np.sin(w * t + ph)
        out.append((a, d, dd))
    return out


def hover(t, g: float) -> dict:
    """The aircraft inputs of a hover with attitude wander: specific force, body rates p, q, r
    and their derivatives (Z-Y-X Euler kinematics, differentiated exactly)."""
    (phi, dphi, ddphi), (th, dth, ddth), (_, dpsi, ddpsi) = euler(t)
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
    p = dphi - dpsi * st
    q = dth * cf + dpsi * sf * ct
    r = -dth * sf + dpsi * cf * ct
    dp = ddphi - ddpsi * st - dpsi * ct * dth
    dq = ddth * cf - dth * sf * dphi + ddpsi * sf * ct + dpsi * (cf * dphi * ct - sf * st * dth)
    dr = -ddth * sf - dth * cf * dphi + ddpsi * cf * ct + dpsi * (-sf * dphi * ct - cf * st * dth)
    return {"ac_f_x": g * st, "ac_f_y": -g * sf * ct, "ac_f_z": -g * cf * ct,
            "ac_w_x": p, "ac_w_y": q, "ac_w_z": r, "ac_dw_x": dp, "ac_dw_y": dq, "ac_dw_z": dr}


def rotor(t, g: float, scale=(1.0, 1.0, 1.0)) -> dict:
    w = 2 * np.pi * BLADES * ROTOR_HZ
    return {f"mount_f_{x}": s * a * g * np.sin(w * t + 0.7 * i)
            for i, (x, a, s) in enumerate(zip("xyz", VIBRATION_G, scale))}


def line(t, y, freq: float) -> float:
    """Amplitude of the sinusoid at freq in y (least squares with a constant)."""
    w = 2 * np.pi * freq
    m = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef = np.linalg.lstsq(m, y, rcond=None)[0]
    return float(np.hypot(coef[0], coef[1]))


def linear_rate_error(sv: dict, freq: float, torque: float) -> float:
    """|omega| at freq for a torque amplitude on the elevation (friction off, base at rest):
    J s omega = k_t i + T, (L s + R) i = u - k_e omega, u = -K(z) ZOH omega with the PI sampled
    at T_sample (backward-rectangle integrator) and held."""
    s = 2j * np.pi * freq
    ts = sv["T_sample"]
    z = np.exp(s * ts)
    pi = sv["el_K_p"] + sv["el_K_i"] * ts * z / (z - 1)
    zoh = (1 - np.exp(-s * ts)) / (s * ts)
    k = pi * zoh
    j, kt, ke, r, ind = (sv[n] for n in ("el_J", "el_k_t", "el_k_e", "el_R", "el_L"))
    return float(abs(torque / (j * s + kt * (ke + k) / (ind * s + r))))


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--stop", type=float, default=6.0, help="simulated time [s] (default 6)")
    args = p.parse_args(argv)
    out = c.out_dir(args)
    c.check(args.stop >= SETTLE + 2, f"--stop {args.stop} leaves less than 2 s after the {SETTLE} s transient")

    from fmpy import read_model_description, simulate_fmu
    fmu = c.fmu_file(args, "GimbalClosedLoop")
    md = read_model_description(fmu)
    sv = c.start_values(md)
    g = sv["g"]
    t = np.arange(int(round(args.stop / H)) + 1) * H
    vib_hz = BLADES * ROTOR_HZ
    base = dict(MOUNT, carrier_frame=1, theta_0=THETA_0)
    outputs = [name for name, *_ in PANELS] + ["omega_el", "theta", "E_bus", "u_az", "u_el", "i_az", "i_el"]

    def run(signals: dict, **params):
        res = simulate_fmu(fmu, stop_time=args.stop, output_interval=H, input=c.input_signals(md, t, **signals),
                           start_values=dict(base, **params), output=outputs)
        keep = res["time"] >= SETTLE
        return res, keep

    def rms(res, keep, name):
        return float(np.sqrt(np.mean(res[name][keep] ** 2)))

    flight = dict(hover(t, g), **rotor(t, g))
    runs = {"off": run(flight, ff_mode=0), "on": run(flight, ff_mode=FF_ON),
            "no unbalance": run(flight, ff_mode=0, r_E_x=0.0, r_E_z=0.0)}
    runs["on, rigid body"] = run(flight, ff_mode=FF_ON, rigid_body=True)
    # The gyros on the payload against the azimuth frame: at this look angle, without the
    # azimuth's friction, and looking DOWN rad down (each pair feedforward on).
    gyros = {}
    for label, params in (("level", {}), ("level, no azimuth friction", {"az_friction": False}),
                          (f"{DOWN} rad down", {"theta_0": -DOWN})):
        pair = [run(flight, ff_mode=FF_ON, gyro_placement=p, **params) for p in (0, 1)]
        gyros[label] = [rms(res, keep, "omega_los_xel") for res, keep in pair]
        print(f"  omega_los_xel RMS, {label}: gyro on the azimuth frame {gyros[label][0]:.3e}, on the payload "
              f"{gyros[label][1]:.3e} rad/s ({gyros[label][0] / gyros[label][1]:.1f}x)")
    rows = []
    for label, (res, keep) in runs.items():
        rows.append([label, rms(res, keep, "omega_los_el"), rms(res, keep, "omega_los_xel"),
                     line(res["time"][keep], res["omega_los_el"][keep], vib_hz)])
        print(f"  {label:13s} RMS omega_los_el {rows[-1][1]:.3e} rad/s, omega_los_xel {rows[-1][2]:.3e} rad/s, "
              f"{vib_hz:.1f} Hz line {rows[-1][3]:.3e} rad/s")
    by = {r[0]: r for r in rows}
    # The bus: its mean power after the transient, E_bus against the trapezoid of P_bus over the same
    # window, and P_bus against the contract's formula from the voltages and currents shown.
    eta = sv["drive_efficiency"]
    power = {}
    for label in ("off", "on"):
        res, keep = runs[label]
        tk, pk = res["time"][keep], res["P_bus"][keep]
        energy = float(res["E_bus"][keep][-1] - res["E_bus"][keep][0])
        trapezoid = float(np.sum(0.5 * (pk[1:] + pk[:-1]) * np.diff(tk)))
        p_axes = [res[f"u_{a}"] * res[f"i_{a}"] for a in ("az", "el")]
        formula = sum(np.where(p > 0, p / eta, p * eta) for p in p_axes) + sv["P_idle"]
        power[label] = {"mean": energy / float(tk[-1] - tk[0]), "energy": energy, "trapezoid": trapezoid,
                        "formula_error": float(np.max(np.abs(res["P_bus"] - formula)))}
        print(f"  {label:13s} bus: mean P_bus {power[label]['mean']:.3f} W, E_bus {energy:.4f} J over the window "
              f"(trapezoid of P_bus {trapezoid:.4f} J), P_bus against sum u i / eta: {power[label]['formula_error']:.1e} W")
    improvement = by["off"][1] / by["on"][1]
    # The full 4-per-rev line, eq 6 at theta ~ 0: a_E = a_B = -mount_f, T = m_E (r_Ez a_Ex - r_Ex a_Ez).
    w = 2 * np.pi * vib_hz
    phasor = {x: -a * g * np.exp(0.7j * i) for i, (x, a) in enumerate(zip("xyz", VIBRATION_G))}
    torque_full = abs(sv["m_E"] * (sv["r_E_z"] * phasor["x"] - sv["r_E_x"] * phasor["z"]))
    line_full = linear_rate_error(sv, vib_hz, torque_full)
    # The feedforward removes the unbalance's share; what is left is the no-unbalance run's. The
    # 4-per-rev line is part of that share (the attitude's gravity and the lever arm add more), so
    # RMS off^2 >= RMS no unbalance^2 + line^2 / 2.
    expected_improvement = float(np.sqrt(1 + by["off"][3] ** 2 / 2 / by["no unbalance"][1] ** 2))
    print(f"  4-per-rev torque {torque_full:.3e} N.m -> linear loop line {line_full:.3e} rad/s (w = {w:.1f} rad/s); "
          f"improvement at least {expected_improvement:.3f}x (the line's share), measured {improvement:.3f}x")

    # The 4-per-rev line alone (vertical only, friction off, level hover, no wander): eq 6 at theta = 0
    # gives T = -m_E r_Ex a_Ez with a_Ez = -mount_f_z, so |T| = m_E r_Ex a_z.
    at_rest = {"ac_f_z": np.full_like(t, -g), **rotor(t, g, scale=(0.0, 0.0, 1.0))}
    res, keep = run(at_rest, ff_mode=0, el_friction=False, az_friction=False, theta_0=0.0)
    measured = line(res["time"][keep], res["omega_el"][keep], vib_hz)
    torque = sv["m_E"] * sv["r_E_x"] * VIBRATION_G[2] * g
    expected = linear_rate_error(sv, vib_hz, torque)
    print(f"  4-per-rev line alone, friction off: |T| = {torque:.3e} N.m, omega_el at {vib_hz:.1f} Hz "
          f"{measured:.3e} rad/s (linear loop {expected:.3e} rad/s, ratio {measured / expected:.3f})")

    text = c.write_table(out / "helicopter", ["run", "rms_omega_los_el", "rms_omega_los_xel", "line_4_per_rev"],
                         rows + [["vibration alone, friction off", np.nan, np.nan, measured],
                                 ["linear loop (analytic)", np.nan, np.nan, expected]],
                         fmt={"rms_omega_los_el": "{:.3e}", "rms_omega_los_xel": "{:.3e}", "line_4_per_rev": "{:.3e}"},
                         title=f"GimbalClosedLoop.fmu under a hovering helicopter (mount {MOUNT['mount_x']} m forward, "
                               f"{MOUNT['mount_z']} m down; rotor {ROTOR_HZ} Hz x {BLADES} blades = {vib_hz:.1f} Hz), "
                               f"RMS for t >= {SETTLE:g} s [rad/s]; off = ff_mode 0, on = ff_mode {FF_ON}; "
                               f"improvement {improvement:.2f}x")
    print(text, end="")

    plt = c.pyplot()
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(8, 2.6 * len(PANELS)), sharex=True, layout="constrained")
    for ax, (name, scale, ylabel, stat) in zip(np.atleast_1d(axes), PANELS):
        for label, color in (("off", "C0"), ("on", "C1")):
            res, keep = runs[label]
            value = (f"RMS {rms(res, keep, name):.2e} rad/s" if stat == "rms"
                     else f"mean {power[label]['mean']:.2f} W")
            ax.plot(res["time"], res[name] * scale, lw=0.5, color=color,
                    label=f"ff_mode {0 if label == 'off' else FF_ON} ({label}): {value}")
        lim = 1.3 * scale * max(np.max(np.abs(runs[k][0][name][runs[k][1]])) for k in ("off", "on"))
        ax.set_ylim(-lim if stat == "rms" else min(0.0, -0.05 * lim), lim)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7, loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("time t [s]")
    fig.suptitle(f"Sight under a helicopter's nose in hover: attitude wander 0.1-2 Hz, rotor 4/rev {vib_hz:.1f} Hz "
                 f"at the mount\nLOS inertial rates, feedforward off and on (ff_mode {FF_ON}): "
                 f"elevation {improvement:.1f}x lower; the bus power", fontsize=10)
    c.save(fig, out / "helicopter_los_rates.png")

    # The two-body gimbal against the per-axis model, feedforward on.
    rigid_rows = {}
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.8), sharex=True, layout="constrained")
    for k, (ax, (name, scale, ylabel, _)) in enumerate(zip(axes, PANELS[:2])):
        (a, keep), (b, _) = runs["on"], runs["on, rigid body"]
        diff = float(np.sqrt(np.mean((b[name][keep] - a[name][keep]) ** 2)))
        rigid_rows[name] = {"per_axis": rms(a, keep, name), "rigid": rms(b, keep, name), "difference": diff}
        for res, label, color in ((a, "rigid_body false (per axis, eqs 8-9)", "C1"),
                                  (b, "rigid_body true (two bodies)", "C2")):
            ax.plot(res["time"], res[name] * scale, lw=0.5, color=color,
                    label=f"{label}: RMS {rms(res, keep, name):.2e} rad/s")
        axes[2].plot(a["time"], (b[name] - a[name]) * 1e6, lw=0.5, color=f"C{3 + k}",
                     label=f"{name}: RMS {diff:.2e} rad/s")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7, loc="upper right")
        print(f"  {name}: per axis RMS {rigid_rows[name]['per_axis']:.3e}, two bodies {rigid_rows[name]['rigid']:.3e}, "
              f"difference RMS {diff:.3e} rad/s")
    axes[2].set_ylabel("two bodies - per axis [µrad/s]")
    axes[2].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(f"The same hover, feedforward on (ff_mode {FF_ON}): the per-axis plant and the two-body gimbal\n"
                 "(gyroscopic coupling, the base's angular acceleration)", fontsize=10)
    c.save(fig, out / "helicopter_rigid_body.png")

    summary = {"rms_off": by["off"][1], "rms_on": by["on"][1], "rms_no_unbalance": by["no unbalance"][1],
               "xel_off": by["off"][2], "xel_on": by["on"][2], "improvement": improvement,
               "line_off": by["off"][3], "line_on": by["on"][3], "vibration_hz": vib_hz,
               "line_measured": measured, "line_expected": expected, "line_torque": torque,
               "line_full_expected": line_full, "expected_improvement": expected_improvement,
               "power": power, "rigid_body": rigid_rows, "gyros": gyros}
    c.check(abs(measured / expected - 1) <= LINE_TOLERANCE,
            f"the {vib_hz:.1f} Hz rate error {measured:.3e} rad/s is not the linear loop's {expected:.3e} rad/s")
    c.check(abs(by["on"][1] / by["no unbalance"][1] - 1) <= RESIDUAL_TOLERANCE,
            f"with the feedforward on, the RMS elevation LOS rate {by['on'][1]:.3e} rad/s is not the balanced "
            f"plant's {by['no unbalance'][1]:.3e} rad/s")
    c.check(expected_improvement <= improvement <= (1 + RESIDUAL_TOLERANCE) * by["off"][1] / by["no unbalance"][1],
            f"improvement {improvement:.3f}x outside [{expected_improvement:.3f}, balanced plant's bound]: the "
            "feedforward removes at least the 4-per-rev share and at most the whole unbalance")
    c.check(abs(by["off"][3] / line_full - 1) <= FULL_LINE_TOLERANCE,
            f"the {vib_hz:.1f} Hz line {by['off'][3]:.3e} rad/s with feedforward off is far from the linear "
            f"loop's {line_full:.3e} rad/s")
    c.check(by["off"][3] / by["on"][3] >= MIN_LINE_DROP,
            f"the feedforward lowers the {vib_hz:.1f} Hz line only {by['off'][3] / by['on'][3]:.1f}x (need >= {MIN_LINE_DROP})")
    for label in ("level, no azimuth friction", f"{DOWN} rad down"):
        a, b = gyros[label]
        c.check(a >= MIN_XEL_DROP * b, f"{label}: the gyros on the payload lower omega_los_xel only {a / b:.2f}x "
                                       f"(need >= {MIN_XEL_DROP})")
    for name, r in rigid_rows.items():
        c.check(abs(r["rigid"] / r["per_axis"] - 1) <= RIGID_TOLERANCE and r["difference"] > 0,
                f"{name}: the two-body plant's RMS {r['rigid']:.3e} rad/s against the per-axis "
                f"{r['per_axis']:.3e} rad/s (difference {r['difference']:.3e})")
    for label, pw in power.items():
        c.check(abs(pw["energy"] - pw["trapezoid"]) <= 0.01 * abs(pw["energy"]),
                f"ff {label}: E_bus grew {pw['energy']:.4f} J, the trapezoid of P_bus says {pw['trapezoid']:.4f} J")
        c.check(pw["formula_error"] <= 1e-9 * max(1.0, pw["mean"]),
                f"ff {label}: P_bus is {pw['formula_error']:.1e} W off sum(u i / eta) + P_idle")
    return summary


if __name__ == "__main__":
    c.run_main(main)
