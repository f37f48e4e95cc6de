"""Pointing (fmu/CONTRACT.md, "Pointing") through the FMUs.

- The line of sight in N (los_bearing, los_elevation) against the contract's formula, computed
  here with numpy from the Z-Y-X attitude and eqs (1)-(3).
- An orbit in the aircraft frame, pointing_mode 2 at a ground target, with the gyros on the
  azimuth frame and on the payload: plant FMU + controller FMU in a Gauss-Seidel master at
  h = T_sample (the controller reading the plant's omega_los_xel) reproduce the closed-loop FMU,
  and the pointing error after a 3 s acquisition is within the goal.
- Model Exchange with fmpy's CVODE (FMI 2.0 and 3.0): a body-angle step with the gyros on the
  payload and their low-pass on (the azimuth gyro's state then reads the cross-elevation rate)
  follows the Co-Simulation run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmi3_helpers import fmu3_path
from fmu_helpers import first_mismatch, fmu_path, report

H = 0.005
G = 9.81


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def _zyx(roll, pitch, yaw):
    return _rx(roll) @ _ry(pitch) @ _rz(yaw)


def test_the_line_of_sight_in_n_follows_the_contract(plant, new_sim):
    mount = dict(mount_roll=0.3, mount_pitch=-0.2, mount_yaw=0.5)
    nav = dict(nav_roll=0.1, nav_pitch=-0.15, nav_yaw=2.0)
    for psi_0, theta_0 in [(0.4, -0.6), (-2.5, 0.3), (3.0, -1.5)]:
        s = new_sim(plant)
        s.init(params=dict(mount, carrier_frame=1, psi_0=psi_0, theta_0=theta_0), inputs=nav, stop=1.0)
        bearing, elevation = s.get("los_bearing", "los_elevation")
        r_be = _ry(theta_0) @ _rz(psi_0)
        c = _zyx(mount["mount_roll"], mount["mount_pitch"], mount["mount_yaw"])
        c_n = _zyx(nav["nav_roll"], nav["nav_pitch"], nav["nav_yaw"])
        b = c_n.T @ c.T @ r_be.T @ np.array([1.0, 0.0, 0.0])
        assert abs(bearing - math.atan2(b[1], b[0])) < 1e-14
        assert abs(elevation - math.atan2(-b[2], math.hypot(b[0], b[1]))) < 1e-14


def _orbit(t, radius=1500.0, height=300.0, speed=40.0):
    """A coordinated turn about the origin (turning right): navigation and the aircraft's inputs."""
    w = speed / radius
    phi = w * t
    bank = math.atan(speed * w / G)
    nav = dict(nav_roll=bank, nav_pitch=0.0, nav_yaw=phi + math.pi / 2,
               nav_pos_n=radius * math.cos(phi), nav_pos_e=radius * math.sin(phi), nav_pos_d=-height,
               nav_vel_n=-speed * math.sin(phi), nav_vel_e=speed * math.cos(phi), nav_vel_d=0.0)
    # Body rates (0, w sin(bank), w cos(bank)) and the specific force along -z_body in a level
    # coordinated turn; a 21 Hz rotor vibration at the mount.
    vib = 2 * math.pi * 21.0 * t
    aircraft = dict(ac_w_x=0.0, ac_w_y=w * math.sin(bank), ac_w_z=w * math.cos(bank),
                    ac_f_x=0.0, ac_f_y=0.0, ac_f_z=-math.hypot(G, speed * w),
                    mount_f_x=0.3 * math.sin(vib), mount_f_y=0.2 * math.sin(vib + 1.0),
                    mount_f_z=1.0 * math.sin(vib + 0.5))
    return nav, aircraft


PARAMS = dict(carrier_frame=1, mount_x=2.0, mount_z=1.0, ff_mode=1)
SECONDS = 8.0


def _split_and_closed_loop(plant, controller, closed_loop, new_sim, params, inputs, n):
    """The closed-loop FMU, and plant FMU + controller FMU in a Gauss-Seidel master at h =
    T_sample (controller first, reading the plant's gyros, encoders and omega_los_xel after the
    plant has the step's base motion: omega_los_xel feeds w_B through), on the inputs
    `inputs(k)` of step k: (max |difference|, the closed loop's outputs, their names)."""
    shared = [n_ for n_ in closed_loop.real_outputs if n_ in plant.real_outputs or n_ in controller.real_outputs]

    def own(info, values):
        return {k: v for k, v in values.items() if k in info.inputs}

    def split(info):
        return {k: v for k, v in params.items() if k in info.vars and info.vars[k].causality == "parameter"}

    cl = new_sim(closed_loop)
    cl.init(params=params, inputs=own(closed_loop, inputs(0)), stop=n * H)
    ref = np.empty((n, len(shared)))
    for k in range(n):
        cl.set(own(closed_loop, inputs(k)))
        cl.step(k * H, H)
        ref[k] = cl.get(*shared)

    feedback = ["omega_az", "omega_el", "psi", "theta", "omega_los_xel"]
    p, c = new_sim(plant), new_sim(controller)
    p.init(params=split(plant), inputs=own(plant, inputs(0)), stop=n * H)
    c.init(params=split(controller), inputs=dict(own(controller, inputs(0)), **dict(zip(feedback, p.get(*feedback)))),
           stop=n * H)
    got = np.empty((n, len(shared)))
    for k in range(n):
        # The plant's inputs of the step first: omega_los_xel feeds w_B (ac_w) through.
        p.set(own(plant, inputs(k)))
        c.set(dict(own(controller, inputs(k)), **dict(zip(feedback, p.get(*feedback)))))
        c.step(k * H, H)
        p.set(dict(zip(["u_az", "u_el"], c.get("u_az", "u_el"))))
        p.step(k * H, H)
        values = dict(zip(plant.real_outputs, p.get(*plant.real_outputs)))
        values.update(zip(controller.real_outputs, c.get(*controller.real_outputs)))
        got[k] = [values[n_] for n_ in shared]
    worst = float(np.max(np.abs(got - ref)))
    times = (np.arange(n) + 1) * H
    assert worst <= 1e-9, first_mismatch(got, ref, shared, times, 1e-9)
    return worst, ref, shared


@pytest.mark.parametrize("gyro_placement", [0, 1])
def test_an_orbit_pointed_at_a_target_split_and_closed_loop_agree(gyro_placement, plant, controller,
                                                                  closed_loop, new_sim):
    n = round(SECONDS / H)
    command = dict(pointing_mode=2, target_n=0.0, target_e=0.0, target_d=0.0)

    def inputs(k):
        nav, aircraft = _orbit(k * H)
        return dict(nav, **aircraft, **command)

    worst, ref, shared = _split_and_closed_loop(plant, controller, closed_loop, new_sim,
                                                dict(PARAMS, gyro_placement=gyro_placement), inputs, n)
    times = (np.arange(n) + 1) * H
    error = ref[:, shared.index("point_error")]
    after = error[times >= 3.0]
    rms, peak = float(np.sqrt(np.mean(after ** 2))), float(np.max(after))
    report(f"pointing, orbit (1500 m, 300 m up, 40 m/s), gyro_placement {gyro_placement}: split vs closed loop "
           f"{worst:.1e}; point_error after 3 s {rms:.2e} rad RMS, {peak:.2e} rad peak")
    assert rms <= 1e-3 and peak <= 5e-3, (rms, peak)
    assert float(np.max(error[:100])) > 0.1, "the acquisition must start away from the target"


@pytest.mark.parametrize("gyro_placement", [0, 1])
def test_hold_and_body_on_a_turning_base_split_and_closed_loop_agree(gyro_placement, plant, controller,
                                                                     closed_loop, new_sim):
    """carrier_frame 0, the base turning (w_B read by the plant and by the controller's pointing
    loop) with its attitude wandering: rate mode, then body angles from 0.5 s, hold from 1.5 s."""
    n = round(3.0 / H)

    def inputs(k):
        t = k * H
        mode = 0 if t < 0.5 else (1 if t < 1.5 else 3)
        return dict(pointing_mode=mode, psi_cmd=0.3, theta_cmd=-0.4, omega_el_ref=0.1,
                    w_B_x=0.05 * math.sin(3 * t), w_B_y=-0.03, w_B_z=0.1 * math.cos(2 * t),
                    nav_roll=0.05 * math.sin(1.3 * t), nav_pitch=-0.02 * t, nav_yaw=0.1 * t)

    worst, ref, shared = _split_and_closed_loop(plant, controller, closed_loop, new_sim,
                                                dict(gyro_placement=gyro_placement, theta_0=-0.2), inputs, n)
    report(f"pointing, rate/body/hold on a turning base, gyro_placement {gyro_placement}: split vs closed loop "
           f"{worst:.1e} over {len(shared)} outputs")
    j = shared.index("point_error")
    assert np.max(ref[:100, j]) == 0.0 and np.max(ref[100:300, j]) > 0.01, "modes 0 and 1 must show"


@pytest.mark.parametrize("standard", ["2", "3"])
def test_model_exchange_follows_co_simulation_with_the_gyros_on_the_payload(standard):
    path = fmu_path("GimbalClosedLoop") if standard == "2" else fmu3_path("GimbalClosedLoop")
    start = dict(pointing_mode=1, psi_cmd=0.3, theta_cmd=-0.2, gyro_placement=1, gyro_bandwidth=100.0,
                 w_B_x=0.05, theta_0=-0.4)
    runs = {kind: simulate_fmu(str(path), fmi_type=kind, solver="CVode", start_values=start, stop_time=2.0,
                               output_interval=H, relative_tolerance=1e-9, output=["psi", "theta", "point_error"])
            for kind in ("CoSimulation", "ModelExchange")}
    cs, me = runs["CoSimulation"], runs["ModelExchange"]
    t = np.arange(0.0, 2.0, H)
    worst = max(float(np.max(np.abs(np.interp(t, me["time"], me[n]) - np.interp(t, cs["time"], cs[n]))))
                for n in ("psi", "theta"))
    report(f"pointing, body step with the gyros on the payload (FMI {standard}.0): Model Exchange vs "
           f"Co-Simulation max |angle difference| {worst:.1e} rad")
    assert worst < 1e-5, worst
    assert abs(cs["psi"][-1] - 0.3) < 1e-3 and abs(cs["theta"][-1] + 0.2) < 1e-3


def test_the_pointing_outputs_signs_and_range(controller, new_sim):
    """The controller alone at its preview of t_0: a body command 0.02 rad above and 0.01 rad
    right of the boresight gives point_error_el 0.02 (up) and point_error_xel 0.01 (right); a
    target 1000 m ahead, target_range 1000 m."""
    s = new_sim(controller)
    s.init(params={}, inputs=dict(pointing_mode=1, psi_cmd=0.01, theta_cmd=0.02), stop=1.0)
    error, el, xel = s.get("point_error", "point_error_el", "point_error_xel")
    assert abs(el - 0.02) < 1e-5 and abs(xel - 0.01) < 1e-5, (el, xel)
    assert abs(error - math.hypot(el, xel)) < 1e-6
    s = new_sim(controller)
    s.init(params={}, inputs=dict(pointing_mode=2, target_n=1000.0, target_e=5.0, nav_pos_e=5.0), stop=1.0)
    assert s.get("target_range", "point_error") == [1000.0, 0.0]
