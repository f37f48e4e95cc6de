#!/usr/bin/env python3
"""Target pointing from an aircraft orbiting a ground point: the pointing error, the line-of-sight rates, the gimbal angles and the ground track.

GimbalClosedLoop.fmu in aircraft mode (carrier_frame = 1), the sight under the nose (2 m ahead of
and 1 m below the reference point), pointing_mode 2 at a target on the ground at the orbit's
centre. The flight is a level coordinated turn, kinematically consistent: radius R, height h and
speed V give the turn rate w = V/R and the bank atan(V w / g); the navigation inputs (attitude
Z-Y-X, position and velocity in the local north-east-down frame) follow the circle, the body rates
are (0, w sin(bank), w cos(bank)) and the specific force (0, 0, -hypot(g, V w)) in body axes; a
four-blade rotor's 21.2 Hz shakes the mount (mount_f_*). The gimbal starts at psi = theta = 0
(looking ahead, level) and acquires the target, which lies to the right and below.

    .venv/bin/python examples/orbit.py [--out DIR] [--stop 20] [--gyro-placement 0|1]

Writes orbit.png and orbit.{csv,txt}. Fails unless the pointing error after the 3 s acquisition
is at most 1 mrad RMS and 5 mrad peak (the interface's goal), measured two ways: the controller's
point_error at its samples, and the angle between the boresight (the plant's joint angles under
the true attitude) and the true line from the gimbal centre to the target, computed here. The
ground-track panel draws the plant's line of sight in N (los_bearing, los_elevation) down to the
ground every second.
"""

from __future__ import annotations

import math

import numpy as np

import _common as c

H = 0.005  # s: the inputs' grid, the controller's period
RADIUS, HEIGHT, SPEED = 1500.0, 300.0, 40.0  # m, m, m/s
MOUNT = {"mount_x": 2.0, "mount_y": 0.0, "mount_z": 1.0}
ACQUISITION = 3.0  # s
ROTOR_HZ, VIBRATION = 21.2, (0.3, 0.2, 1.0)  # Hz; m/s2 along x_B, y_B, z_B
GOAL_RMS, GOAL_PEAK = 1e-3, 5e-3  # rad


def flight(t: np.ndarray, g: float) -> dict:
    """The orbit's navigation and aircraft inputs on the grid t."""
    w = SPEED / RADIUS
    phi = w * t
    bank = math.atan(SPEED * w / g)
    one = np.ones_like(t)
    vib = 2 * np.pi * ROTOR_HZ * t
    return {
        "nav_roll": bank * one, "nav_pitch": 0.0 * one, "nav_yaw": phi + np.pi / 2,
        "nav_pos_n": RADIUS * np.cos(phi), "nav_pos_e": RADIUS * np.sin(phi), "nav_pos_d": -HEIGHT * one,
        "nav_vel_n": -SPEED * np.sin(phi), "nav_vel_e": SPEED * np.cos(phi), "nav_vel_d": 0.0 * one,
        "ac_w_x": 0.0 * one, "ac_w_y": w * math.sin(bank) * one, "ac_w_z": w * math.cos(bank) * one,
        "ac_f_x": 0.0 * one, "ac_f_y": 0.0 * one, "ac_f_z": -math.hypot(g, SPEED * w) * one,
        **{f"mount_f_{x}": a * np.sin(vib + i) for i, (x, a) in enumerate(zip("xyz", VIBRATION))},
    }


def true_error(res, signals: dict, t: np.ndarray) -> np.ndarray:
    """The angle between the boresight (from the plant's joint angles and the true attitude) and
    the line from the gimbal centre (p + C_N^T r) to the target at the origin, from the flight's
    truth at each output time (the FMU's navigation inputs are the values held over the step
    before, so its own los_bearing lags the turning airframe by one step)."""
    roll, pitch, yaw = (np.interp(res["time"], t, signals[n]) for n in ("nav_roll", "nav_pitch", "nav_yaw"))
    p = np.stack([np.interp(res["time"], t, signals[f"nav_pos_{a}"]) for a in "ned"], axis=1)
    r = np.array([MOUNT["mount_x"], MOUNT["mount_y"], MOUNT["mount_z"]])
    out = np.empty(len(res["time"]))
    for k in range(len(out)):
        sr, cr, sp, cp, sy, cy = (math.sin(roll[k]), math.cos(roll[k]), math.sin(pitch[k]), math.cos(pitch[k]),
                                  math.sin(yaw[k]), math.cos(yaw[k]))
        rx = np.array([[1, 0, 0], [0, cr, sr], [0, -sr, cr]])
        ry = np.array([[cp, 0, -sp], [0, 1, 0], [sp, 0, cp]])
        rz = np.array([[cy, sy, 0], [-sy, cy, 0], [0, 0, 1]])
        centre = p[k] + (rx @ ry @ rz).T @ r
        d = -centre / np.linalg.norm(centre)
        # The boresight x_E in N from the joint angles and the true attitude (the mount is not
        # turned: C = I): b = C_N^T (R_B^E)^T (1, 0, 0).
        ps, th = res["psi"][k], res["theta"][k]
        b = (rx @ ry @ rz).T @ np.array([math.cos(ps) * math.cos(th), math.sin(ps) * math.cos(th), -math.sin(th)])
        out[k] = math.atan2(np.linalg.norm(np.cross(b, d)), float(b @ d))
    return out


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--stop", type=float, default=20.0, help="simulated time [s] (default 20)")
    p.add_argument("--gyro-placement", type=int, choices=(0, 1), default=0,
                   help="0 the azimuth gyro on the azimuth frame (default), 1 both gyros on the payload")
    args = p.parse_args(argv)
    out = c.out_dir(args)
    c.check(args.stop >= ACQUISITION + 2, f"--stop {args.stop} leaves less than 2 s after the acquisition")

    from fmpy import read_model_description, simulate_fmu
    fmu = c.fmu_file(args, "GimbalClosedLoop")
    md = read_model_description(fmu)
    sv = c.start_values(md)
    t = np.arange(int(round(args.stop / H)) + 1) * H
    signals = flight(t, sv["g"])
    outputs = ["point_error", "point_error_el", "point_error_xel", "target_range", "omega_los_el",
               "omega_los_xel", "psi", "theta", "los_bearing", "los_elevation"]
    res = simulate_fmu(fmu, stop_time=args.stop, output_interval=H,
                       input=c.input_signals(md, t, pointing_mode=2, **signals),
                       start_values=dict(MOUNT, carrier_frame=1, ff_mode=1, gyro_placement=args.gyro_placement),
                       output=outputs)
    after = res["time"] >= ACQUISITION
    error = res["point_error"]
    truth = true_error(res, signals, t)
    stats = {"rms": float(np.sqrt(np.mean(error[after] ** 2))), "peak": float(np.max(error[after])),
             "true_rms": float(np.sqrt(np.mean(truth[after] ** 2))), "true_peak": float(np.max(truth[after])),
             "xel_rms": float(np.sqrt(np.mean(res["omega_los_xel"][after] ** 2))),
             "el_rms": float(np.sqrt(np.mean(res["omega_los_el"][after] ** 2))),
             "range": float(np.mean(res["target_range"][after]))}
    text = c.write_table(out / "orbit", ["quantity", "value"],
                         [["point_error RMS after 3 s [rad]", stats["rms"]],
                          ["point_error peak after 3 s [rad]", stats["peak"]],
                          ["true error RMS after 3 s [rad]", stats["true_rms"]],
                          ["true error peak after 3 s [rad]", stats["true_peak"]],
                          ["omega_los_el RMS [rad/s]", stats["el_rms"]],
                          ["omega_los_xel RMS [rad/s]", stats["xel_rms"]],
                          ["mean target_range [m]", stats["range"]]],
                         fmt={"value": "{:.3e}"},
                         title=f"GimbalClosedLoop.fmu orbiting a ground target: R {RADIUS:g} m, {HEIGHT:g} m up, "
                               f"{SPEED:g} m/s, rotor {ROTOR_HZ} Hz at the mount, gyro_placement {args.gyro_placement}")
    print(text, end="")

    plt = c.pyplot()
    fig = plt.figure(figsize=(10, 8), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    ax = fig.add_subplot(grid[0, 0])
    ax.semilogy(res["time"], np.maximum(error, 1e-9), lw=0.6, label="point_error (controller, at its samples)")
    ax.semilogy(res["time"], np.maximum(truth, 1e-9), lw=0.6, ls="--", label="from the flight's truth")
    ax.axhline(GOAL_PEAK, color="k", lw=0.5, ls=":")
    ax.axvline(ACQUISITION, color="k", lw=0.5, ls=":")
    ax.set_ylabel("pointing error [rad]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[1, 0], sharex=fig.axes[0])
    for name in ("omega_los_el", "omega_los_xel"):
        value = float(np.sqrt(np.mean(res[name][after] ** 2)))
        ax.plot(res["time"], res[name], lw=0.5, label=f"{name}: RMS after 3 s {value:.2e} rad/s")
    ax.set_ylabel("line-of-sight rates [rad/s]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[2, 0], sharex=fig.axes[0])
    ax.plot(res["time"], res["psi"], lw=0.8, label="psi (azimuth)")
    ax.plot(res["time"], res["theta"], lw=0.8, label="theta (elevation)")
    ax.set_ylabel("gimbal angles [rad]")
    ax.set_xlabel("time t [s]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[:, 1])
    ax.plot(signals["nav_pos_e"], signals["nav_pos_n"], lw=1.0, label="ground track")
    ax.plot([0.0], [0.0], "r+", ms=12, label="target")
    # Where the sight meets the ground, every second.
    every = max(1, int(round(1.0 / H)))
    for k in range(0, len(res["time"]), every):
        tk = res["time"][k]
        pn, pe = np.interp(tk, t, signals["nav_pos_n"]), np.interp(tk, t, signals["nav_pos_e"])
        b, e = res["los_bearing"][k], res["los_elevation"][k]
        if e < -1e-3:
            reach = HEIGHT / math.tan(-e)
            ax.plot([pe, pe + reach * math.sin(b)], [pn, pn + reach * math.cos(b)], color="C1", lw=0.4)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Target pointing from an orbit ({RADIUS:g} m radius, {HEIGHT:g} m up, {SPEED:g} m/s): error after "
                 f"the 3 s acquisition {stats['rms']:.1e} rad RMS, {stats['peak']:.1e} rad peak", fontsize=10)
    c.save(fig, out / "orbit.png")

    c.check(stats["rms"] <= GOAL_RMS and stats["peak"] <= GOAL_PEAK,
            f"point_error after the acquisition {stats['rms']:.2e} rad RMS, {stats['peak']:.2e} peak: the goal is "
            f"{GOAL_RMS} and {GOAL_PEAK}")
    c.check(stats["true_rms"] <= GOAL_RMS and stats["true_peak"] <= GOAL_PEAK,
            f"the true pointing error after the acquisition {stats['true_rms']:.2e} rad RMS, {stats['true_peak']:.2e} "
            f"peak: the goal is {GOAL_RMS} and {GOAL_PEAK}")
    c.check(float(np.max(error[res["time"] < 0.5])) > 0.1, "the acquisition must start away from the target")
    return stats


if __name__ == "__main__":
    c.run_main(main)
