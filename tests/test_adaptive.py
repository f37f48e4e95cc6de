"""The adaptive feedforward through the closed-loop FMU, in fmpy with the carrier's
acceleration given every 0.5 ms as the examples give it:

- elevation, the paper's chirp: from A, B 30 % too large and from A = B = 0, with ff_adapt on,
  every mode's rejection over t in [5, 10] s comes within 1 dB of the same mode with the exact
  (plant's) coefficients and adaptation off; the estimates approach the plant's A, B (eq 17,
  erratum: A = m_E g r_Ez R/k_t, B = m_E g r_Ex R/k_t);
- azimuth, a lateral chirp with r_E = (1, 1, 2) mm and the azimuth turning at 0.2 rad/s: from
  zero coefficients the azimuth rate error falls by >= 20 dB against no feedforward;
- without lateral vibration (the paper's vertical chirp) the azimuth estimates stay at their
  start values to the bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from fmu_helpers import PAPER_PARAMS, paper_a_B_z

H = 0.0005
STOP = 10.0
WINDOW = 5.0  # s: the rejection is measured over [5, 10] s
T = np.arange(int(round(STOP / H)) + 1) * H
CHIRP = paper_a_B_z(T, STOP, offset=0.0)  # the paper's vibration without gravity
HATS = ["ff_el_A_hat", "ff_el_B_hat", "ff_az_P_x0_hat", "ff_az_P_xc_hat", "ff_az_P_xs_hat", "ff_az_P_y_hat"]


def _inputs(md, a_B_y, a_B_z, omega_az_ref, omega_el_ref):
    cols = [("time", float)] + [(v.name, float) for v in md.modelVariables if v.causality == "input"]
    arr = np.zeros(len(T), dtype=cols)
    arr["time"] = T
    arr["a_B_y"], arr["a_B_z"] = a_B_y, a_B_z
    arr["omega_az_ref"], arr["omega_el_ref"] = omega_az_ref, omega_el_ref
    arr["u_bus"] = 28.0  # the nominal bus (0 V is no bus and refused)
    return arr


@pytest.fixture(scope="module")
def fmu(closed_loop_fmu):
    return str(closed_loop_fmu), read_model_description(str(closed_loop_fmu))


def _run(fmu, axis: str, **start):
    """(RMS of omega_<axis> - reference over [5, 10] s, final estimates, result)."""
    path, md = fmu
    if axis == "el":
        signals, ref = _inputs(md, 0.0, 9.81 + CHIRP, 0.0, 0.2), 0.2
        sv = dict(PAPER_PARAMS, **start)
    else:
        signals, ref = _inputs(md, CHIRP, 9.81, 0.2, 0.0), 0.2
        sv = dict({"omega_az_0": 0.2, "r_E_y": 1e-3}, **start)
    res = simulate_fmu(path, stop_time=STOP, output_interval=H, input=signals, start_values=sv,
                       output=[f"omega_{axis}"] + HATS)
    err = res[f"omega_{axis}"] - ref
    rms = float(np.sqrt(np.mean(err[res["time"] >= WINDOW] ** 2)))
    return rms, {n: float(res[n][-1]) for n in HATS}, res


def _db(rms_off, rms):
    return 20.0 * np.log10(rms_off / rms)


@pytest.fixture(scope="module")
def elevation_off(fmu):
    return _run(fmu, "el", ff_mode=0)[0]


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_elevation_adapts_to_within_1_dB_of_the_exact_coefficients(fmu, elevation_off, mode):
    sv = {v.name: float(v.start) for v in fmu[1].modelVariables if v.name in ("ff_el_A", "ff_el_B")}
    a, b = sv["ff_el_A"], sv["ff_el_B"]
    exact = _db(elevation_off, _run(fmu, "el", ff_mode=mode)[0])
    for label, (a0, b0) in {"+30 %": (1.3 * a, 1.3 * b), "zero": (0.0, 0.0)}.items():
        rms, hats, res = _run(fmu, "el", ff_mode=mode, ff_adapt=True, ff_el_A=a0, ff_el_B=b0)
        adapted = _db(elevation_off, rms)
        print(f"mode {mode} from {label}: {adapted:.2f} dB adapting, {exact:.2f} dB exact; "
              f"A^ = {hats['ff_el_A_hat']:.4f}, B^ = {hats['ff_el_B_hat']:.4f} (plant {a:.4f}, {b:.4f})")
        assert adapted > exact - 1.0, f"mode {mode} from {label}: {adapted:.2f} dB vs {exact:.2f} dB exact"
        # The estimates approach the plant's coefficients (eq 17 with the erratum).
        assert abs(hats["ff_el_A_hat"] - a) < 0.1 * a and abs(hats["ff_el_B_hat"] - b) < 0.15 * b, hats
        # The vertical chirp makes no azimuth torque: the azimuth estimates never moved.
        for n in HATS[2:]:
            assert np.all(res[n] == 0.0), f"{n} moved without lateral vibration"


@pytest.mark.parametrize("theta_0", [-0.6, 1.2])
def test_azimuth_feedforward_learned_from_zero_rejects_20_dB(fmu, theta_0):
    off = _run(fmu, "az", theta_0=theta_0, ff_mode=0)[0]
    rms, hats, _ = _run(fmu, "az", theta_0=theta_0, ff_mode=3, ff_adapt=True)
    db = _db(off, rms)
    print(f"azimuth at theta {theta_0}: {db:.2f} dB, estimates {hats}")
    assert db >= 20.0, f"azimuth at theta {theta_0}: {db:.2f} dB"
