"""The aircraft boundary of the built FMUs (fmu/CONTRACT.md, "The aircraft boundary"), through FMI
2.0, with the mount and the formulas written out here:

- the plant and the closed loop in the aircraft frame (carrier_frame = 1, a mount off every axis
  and turned about every axis) show the line of sight of the contract, l = C^T (R_B^E)^T (1, 0, 0),
  omega_los_el = omega_el, omega_los_xel = sin(theta) (R_B^A w_B)_x + cos(theta) omega_az with
  w_B = C w, computed here from the joint angles and rates they output;
- the plant under Model Exchange in the aircraft frame: the directional derivatives of the state
  derivatives, the unbalance torques and the line of sight by the aircraft inputs match central
  differences (the Rust tests check the rest; here the built library is checked).
"""

from __future__ import annotations

from ctypes import c_double

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model

H = 0.005
N = 200
MOUNT = {"mount_x": 2.5, "mount_y": -0.3, "mount_z": 0.8,
         "mount_roll": 0.2, "mount_pitch": -0.3, "mount_yaw": 0.4}
BODY_RATES = {"ac_w_x": 0.04, "ac_w_y": -0.03, "ac_w_z": 0.05}
AIRCRAFT = ["ac_f_x", "ac_f_y", "ac_f_z", "ac_w_x", "ac_w_y", "ac_w_z", "ac_dw_x", "ac_dw_y", "ac_dw_z",
            "mount_f_x", "mount_f_y", "mount_f_z"]
LOS = ["los_az", "los_el", "omega_los_el", "omega_los_xel"]


def body_to_base(roll, pitch, yaw):
    """C = R_x(roll) R_y(pitch) R_z(yaw), frame rotations of eqs (1)-(2)'s form."""
    def rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])

    def ry(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])

    def rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])

    return rx(roll) @ ry(pitch) @ rz(yaw)


C = body_to_base(MOUNT["mount_roll"], MOUNT["mount_pitch"], MOUNT["mount_yaw"])


@pytest.mark.parametrize("which", ["plant", "closed_loop"])
def test_line_of_sight_in_the_aircraft_frame_follows_the_contract(which, request, new_sim):
    info = request.getfixturevalue(which)
    inputs = ({"u_el": 2.0 * np.sin(2 * np.pi * 1.1 * np.arange(N) * H) + 1.0,
               "u_az": 1.5 * np.cos(2 * np.pi * 0.7 * np.arange(N) * H)}
              if which == "plant" else
              {"omega_el_ref": np.full(N, 0.2), "omega_az_ref": np.full(N, 0.1)})
    sim = new_sim(info)
    sim.init(params={"carrier_frame": 1, **MOUNT, "omega_el_0": 0.2, "omega_az_0": 0.1},
             inputs={**BODY_RATES, **{k: v[0] for k, v in inputs.items()}})
    names = ["psi", "theta", "omega_az", "omega_el", *LOS]
    y = sim.run(0.0, H, N, inputs, names)
    psi, theta, omega_az, omega_el, los_az, los_el, omega_los_el, omega_los_xel = y.T
    sight = C.T @ np.array([np.cos(psi) * np.cos(theta), np.sin(psi) * np.cos(theta), -np.sin(theta)])
    w_b = C @ np.array([BODY_RATES["ac_w_x"], BODY_RATES["ac_w_y"], BODY_RATES["ac_w_z"]])
    np.testing.assert_allclose(los_az, np.arctan2(sight[1], sight[0]), rtol=0, atol=1e-13)
    np.testing.assert_allclose(los_el, np.arctan2(-sight[2], np.hypot(sight[0], sight[1])), rtol=0, atol=1e-13)
    np.testing.assert_array_equal(omega_los_el, omega_el)
    xel = np.sin(theta) * (np.cos(psi) * w_b[0] + np.sin(psi) * w_b[1]) + np.cos(theta) * omega_az
    np.testing.assert_allclose(omega_los_xel, xel, rtol=0, atol=1e-13)
    # Not trivial: the sight turns and the mount's orientation shows in the direction.
    assert np.ptp(los_az) > 1e-2 and np.ptp(los_el) > 1e-2
    assert abs(los_az[0] - psi[0]) > 1e-2 or abs(los_el[0] - theta[0]) > 1e-2


def test_model_exchange_derivatives_by_the_aircraft_inputs_are_exact(plant):
    vr = {v.name: v.valueReference for v in plant.md.modelVariables}
    model = FMU2Model(guid=plant.guid, unzipDirectory=str(plant.unzipdir),
                      modelIdentifier=plant.model_identifier, instanceName="aircraft")
    model.instantiate()
    try:
        model.setupExperiment(startTime=0.0)
        model.setInteger([vr["carrier_frame"]], [1])
        params = {**MOUNT, "r_A_x": 0.01, "r_A_y": -0.02, "r_E_y": 2e-4, "theta_0": 0.4, "psi_0": -0.3,
                  "omega_el_0": 0.15}
        model.setReal([vr[n] for n in params], list(params.values()))
        model.enterInitializationMode()
        values = dict(zip(AIRCRAFT, [0.5, -0.3, -9.5, 0.4, -0.6, 0.7, 1.0, -2.0, 0.5, 0.1, 0.2, -0.3]))
        model.setReal([vr[n] for n in values], list(values.values()))
        model.setReal([vr["u_el"], vr["u_az"]], [1.0, -2.0])
        model.exitInitializationMode()
        model.newDiscreteStates()
        model.enterContinuousTimeMode()
        states = [v.name for v in plant.md.modelVariables if v.name.startswith("x_")]
        unknowns = [f"der({x})" for x in states] + ["T_bal_az", "T_bal_el", "psi_dot", *LOS]

        def read():
            n = len(states)
            dx = (c_double * n)()
            model.getDerivatives(dx, n)
            return np.concatenate([dx[:], model.getReal([vr[u] for u in unknowns[n:]])])

        worst = 0.0
        for k in AIRCRAFT:
            d = np.array(model.getDirectionalDerivative([vr[u] for u in unknowns], [vr[k]], [1.0]))
            h = 1e-6 * max(abs(values[k]), 1e-3)
            model.setReal([vr[k]], [values[k] + h])
            up = read()
            model.setReal([vr[k]], [values[k] - h])
            fd = (up - read()) / (2 * h)
            model.setReal([vr[k]], [values[k]])
            scale = max(np.abs(fd).max(), np.abs(d).max(), 1.0)
            err = np.abs(fd - d).max() / scale
            assert err < 1e-6, f"d/d {k}: analytic {d} vs central difference {fd}"
            worst = max(worst, err)
        # The aircraft inputs are read: the torques move with the specific force and the lever arm.
        d = model.getDirectionalDerivative([vr["T_bal_el"]], [vr["ac_f_x"], vr["ac_w_y"]], [1.0, 1.0])
        assert abs(d[0]) > 1e-4
    finally:
        model.terminate()
        model.freeInstance()
