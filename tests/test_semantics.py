"""What the contract's names mean (fmu/CONTRACT.md "Frames and signs", "Sampled controller
semantics"), checked on the FMUs with values computed here from the documented formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contract import default_ff_coefficients
from fmu_helpers import PAPER_PARAMS, fmus_with

M_E, R_E = 3.0, (1e-3, 0.0, 2e-3)
T_SAMPLE = 0.005


def R_BA(psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def R_AE(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def unbalance(psi, theta, a_B, m_A=5.0, r_A=(0.0, 0.0, 0.0)):
    """(T_bal_az, T_bal_el) by eqs (4)-(7) as fmu/CONTRACT.md states them."""
    a_B = np.asarray(a_B, dtype=float)
    a_A = R_BA(psi) @ a_B
    a_E = R_AE(theta) @ a_A
    r_E = np.array(R_E)
    t_el = M_E * (r_E[2] * a_E[0] - r_E[0] * a_E[2])
    r_EA = R_AE(theta).T @ r_E
    t_az = np.cross(m_A * np.array(r_A), a_A)[2] + np.cross(M_E * r_EA, a_A)[2]
    return t_az, t_el


CASES = [
    # psi, theta, a_B
    (0.0, 0.0, (0.0, 0.0, 9.81)),
    (0.5, 0.3, (0.0, 0.0, 9.81)),
    (0.7, -0.4, (1.5, -2.0, 12.0)),
    (-2.0, 1.2, (-3.0, 4.0, 6.0)),
]


@pytest.mark.parametrize("which", fmus_with("omega_el_0"))
@pytest.mark.parametrize("psi,theta,a_B", CASES)
def test_unbalance_torques_follow_eqs_4_to_7(which, psi, theta, a_B, all_infos, new_sim):
    info = all_infos[which]
    sim = new_sim(info)
    sim.setup(0.0, 1.0)
    sim.set(psi_0=psi, theta_0=theta, r_A_x=2e-3, r_A_y=-1e-3)
    sim.enter_init()
    sim.set(a_B_x=a_B[0], a_B_y=a_B[1], a_B_z=a_B[2])
    sim.exit_init()
    t_az, t_el = unbalance(psi, theta, a_B, r_A=(2e-3, -1e-3, 0.0))
    got_az, got_el = sim.get("T_bal_az", "T_bal_el")
    assert got_el == pytest.approx(t_el, rel=1e-9, abs=1e-15), \
        f"T_bal_el at psi={psi}, theta={theta}, a_B={a_B}: {got_el!r}, eq (6) gives {t_el!r}"
    assert got_az == pytest.approx(t_az, rel=1e-9, abs=1e-15), \
        f"T_bal_az at psi={psi}, theta={theta}, a_B={a_B}: {got_az!r}, eq (7) gives {t_az!r}"


@pytest.mark.parametrize("which", fmus_with("omega_el_0"))
def test_joint_rates_and_initial_friction_with_base_rotation(which, all_infos, new_sim):
    """v_az = Omega_az - w_Bz, v_el = Omega_el - (R_B^A w_B)_y; friction starts in steady sliding."""
    info = all_infos[which]
    psi, w = 0.5, (0.03, 0.05, 0.02)
    sim = new_sim(info)
    sim.setup(0.0, 1.0)
    sim.set(psi_0=psi, omega_el_0=0.2, omega_az_0=0.1)
    sim.enter_init()
    sim.set(w_B_x=w[0], w_B_y=w[1], w_B_z=w[2])
    sim.exit_init()
    v_el = 0.2 - (R_BA(psi) @ np.array(w))[1]
    v_az = 0.1 - w[2]
    got = dict(zip(["omega_el", "omega_az", "theta_dot", "psi_dot", "T_fric_el", "T_fric_az"],
                   sim.get("omega_el", "omega_az", "theta_dot", "psi_dot", "T_fric_el", "T_fric_az")))
    assert got["omega_el"] == pytest.approx(0.2, abs=1e-15) and got["omega_az"] == pytest.approx(0.1, abs=1e-15), got
    assert got["theta_dot"] == pytest.approx(v_el, abs=1e-14), f"theta_dot {got['theta_dot']}, expected v_el {v_el}"
    assert got["psi_dot"] == pytest.approx(v_az, abs=1e-14), f"psi_dot {got['psi_dot']}, expected v_az {v_az}"

    def steady(v, t_c=0.03, t_s=0.0664, w_s=0.05, s2=0.0644):
        return math.copysign(t_c + (t_s - t_c) * math.exp(-(v / w_s) ** 2), v) + s2 * v

    assert got["T_fric_el"] == pytest.approx(steady(v_el), rel=1e-9), \
        f"T_fric_el at start {got['T_fric_el']}, steady LuGre at v_el={v_el}: {steady(v_el)}"
    assert got["T_fric_az"] == pytest.approx(steady(v_az), rel=1e-9), \
        f"T_fric_az at start {got['T_fric_az']}, steady LuGre at v_az={v_az}: {steady(v_az)}"


@pytest.mark.parametrize("psi,theta,a_B", CASES)
def test_controller_feedforward_is_eq_21_with_the_cancelling_sign(psi, theta, a_B, controller, new_sim):
    A, B = default_ff_coefficients()
    sim = new_sim(controller)
    sim.setup(0.0, 1.0)
    sim.set(ff_mode=1)
    sim.enter_init()
    sim.set(psi=psi, theta=theta, omega_el=0.0, omega_az=0.0, omega_el_ref=0.0, omega_az_ref=0.0,
            a_B_x=a_B[0], a_B_y=a_B[1], a_B_z=a_B[2])
    sim.exit_init()
    a_E = R_AE(theta) @ R_BA(psi) @ np.array(a_B, dtype=float)
    want = (B * a_E[2] - A * a_E[0]) / 9.81
    got, u_fb, u = sim.get("u_ff_el", "u_fb_el", "u_el")
    assert got == pytest.approx(want, rel=1e-9, abs=1e-14), \
        f"u_ff_el = {got!r} at psi={psi}, theta={theta}, a_B={a_B}; (B a_Ez - A a_Ex)/g = {want!r}"
    assert u_fb == 0.0, f"zero rate error must give u_fb_el = 0, got {u_fb}"
    assert u == pytest.approx(max(-26.0, min(26.0, got)), rel=1e-12), f"u_el {u} vs sat(u_ff_el) {got}"
    # And the feedforward cancels the unbalance torque at stall: k_t (u_ff / R) = -T_bal_el.
    _, t_el = unbalance(psi, theta, a_B)
    assert 0.284 * got / 16.5 == pytest.approx(-t_el, rel=1e-9, abs=1e-14), \
        "u_ff_el does not cancel T_bal_el (its stall torque k_t u_ff / R should be -T_bal_el)"


def _controller(new_sim, controller, e=0.1, K_p=130.0, K_i=1600.0, delay=False, ff_mode=0):
    sim = new_sim(controller)
    sim.setup(0.0, 10.0)
    sim.set(el_K_p=K_p, el_K_i=K_i, ff_mode=ff_mode, computation_delay=delay)
    sim.enter_init()
    sim.set(omega_el=0.2, omega_el_ref=0.2 + e, omega_az=0.0, omega_az_ref=0.0, theta=0.0, psi=0.0,
            a_B_x=0.0, a_B_y=0.0, a_B_z=9.81)
    sim.exit_init()
    return sim


@pytest.mark.parametrize("h", [0.005, 0.010, 0.003, 0.0005])
def test_controller_runs_every_sample_in_the_step(h, controller, new_sim):
    """u_fb,k = K_p e + I_k, I_k+1 = I_k + K_i T e: after doStep(t, h) u_fb_el shows the last sample
    t_k in [t, t+h), so with a constant error it is K_p e + k K_i T e."""
    e, K_p, K_i = 0.1, 130.0, 1600.0
    sim = _controller(new_sim, controller, e, K_p, K_i)
    assert sim.get1("u_fb_el") == pytest.approx(K_p * e, rel=1e-12), "u_fb_el before the first step (sample t_0)"
    n_steps = round(0.03 / h)
    for k in range(n_steps):
        sim.step(k * h, h)
        end = (k + 1) * h
        last = math.ceil(end / T_SAMPLE - 1e-9) - 1  # index of the last sample t_j < t + h
        want = K_p * e + last * K_i * T_SAMPLE * e
        got = sim.get1("u_fb_el")
        assert got == pytest.approx(want, rel=1e-12), \
            (f"h={h}: after doStep({k * h:.4f}, {h}) u_fb_el = {got!r}; the last sample is t_{last} = "
             f"{last * T_SAMPLE:.3f} s, so K_p e + {last} K_i T e = {want!r}")


def test_controller_saturates_and_does_not_wind_up(controller, new_sim):
    sim = _controller(new_sim, controller, e=1.0)  # K_p e = 130 V > u_max = 26 V
    assert sim.get1("u_el") == 26.0, f"u_el {sim.get1('u_el')} should saturate at u_max = 26"
    for k in range(20):
        sim.step(k * T_SAMPLE, T_SAMPLE)
        assert sim.get1("u_el") == 26.0
    # Back to a small error: had the integrator wound up, u_fb_el would carry 20 K_i T e = 160 V.
    sim.set(omega_el_ref=0.2 + 0.01)
    sim.step(20 * T_SAMPLE, T_SAMPLE)
    u_fb, u = sim.get("u_fb_el", "u_el")
    assert u_fb == pytest.approx(130.0 * 0.01, rel=1e-9), \
        f"u_fb_el = {u_fb} after 20 saturated samples; conditional integration should have kept I = 0 (expected 1.3 V)"
    assert u == pytest.approx(1.3, rel=1e-9)
    sim.set(omega_el_ref=0.2 - 1.0)
    sim.step(21 * T_SAMPLE, T_SAMPLE)
    assert sim.get1("u_el") == -26.0, "u_el should saturate at -u_max"


def test_computation_delay_applies_each_sample_one_period_later(controller, new_sim):
    steps = 12
    plain, late = _controller(new_sim, controller), _controller(new_sim, controller, delay=True)
    u_plain, u_late = [], []
    for k in range(steps):
        for sim, out in ((plain, u_plain), (late, u_late)):
            sim.step(k * T_SAMPLE, T_SAMPLE)
            out.append(sim.get1("u_el"))
    assert u_late[1:] == pytest.approx(u_plain[:-1], rel=1e-12), \
        f"with computation_delay u_el should lag one sample: delayed {u_late[:5]} vs plain {u_plain[:5]}"
    assert u_plain[0] != u_plain[1], "the test needs a changing u (integrating error)"


def test_feedforward_can_be_switched_between_steps(closed_loop, new_sim):
    """The paper switches the feedforward on and off mid-experiment (Fig. 13): ff_mode is tunable."""
    from fmu_helpers import PAPER_INPUTS, PAPER_PARAMS, paper_a_B_z

    sim = new_sim(closed_loop).init(params=dict(PAPER_PARAMS, ff_mode=0), inputs=PAPER_INPUTS, stop=10.0)
    h = T_SAMPLE
    ff = []
    for k in range(600):
        if k == 200:
            sim.set(ff_mode=1)
        if k == 400:
            sim.set(ff_mode=0)
        sim.set(a_B_z=float(paper_a_B_z(k * h)))
        sim.step(k * h, h)
        ff.append(sim.get1("u_ff_el"))
    ff = np.array(ff)
    assert np.all(ff[:200] == 0.0), "u_ff_el must be 0 while ff_mode = 0"
    assert np.min(np.abs(ff[200:400])) > 0.1, "u_ff_el must act while ff_mode = 1"
    assert np.all(ff[400:] == 0.0), "u_ff_el must be 0 again after switching ff_mode back to 0"


@pytest.mark.parametrize("h", [0.003, 0.0005, 0.0125])
def test_closed_loop_samples_at_t_k_whatever_the_communication_step(h, closed_loop, new_sim):
    """Constant inputs: outputs at common communication points agree with the h = T_sample run.
    The sample instants are the same, only the integrator's step splits differ, so with a tight
    tolerance (fmi2SetupExperiment) everything, the sampled voltages included, agrees to 1e-8.
    A sample taken at the wrong time would show as volts in u_el (K_p = 130 V.s/rad). The powers
    u i (and their integral E_bus) carry the currents' differences times up to u_max/eta."""
    inputs = {"omega_el_ref": 0.5, "omega_az_ref": -0.1, "a_B_z": 11.0, "a_B_x": 1.0}
    params = dict(PAPER_PARAMS, ff_mode=1)
    stop = 0.6
    outs = closed_loop.real_outputs

    def run(step):
        sim = new_sim(closed_loop).init(params=params, inputs=inputs, stop=stop, tolerance=1e-10)
        return sim.run(0.0, step, round(stop / step), None, outs)

    ref, got = run(T_SAMPLE), run(h)
    common = 0.015 if h in (0.003, 0.0005) else 0.025  # lcm of the grids
    worst = (0.0, "", 0.0)
    for j in range(1, round(stop / common) + 1):
        t = j * common
        a, b = ref[round(t / T_SAMPLE)], got[round(t / h)]
        for name, x, y in zip(outs, a, b):
            if abs(x - y) > worst[0]:
                worst = (abs(x - y), name, t)
            tol = 1e-8 * (26.0 / 0.9 if name in ("P_az", "P_el", "P_bus", "E_bus") else 1.0)
            assert y == pytest.approx(x, abs=tol), \
                f"{name} at t={t:.3f}: {y!r} with h={h}, {x!r} with h=T_sample (tolerance 1e-10)"
    assert np.ptp(ref[:, outs.index("u_el")]) > 1.0, "the run should exercise the controller"


def test_azimuth_voltages_are_pi_feedback_only(controller, new_sim):
    """By default the azimuth has no feedforward (its ff_az_P_* coefficients are 0): u_ff_az is 0 whatever the
    accelerometer and ff_mode, and u_az = u_fb_az = K_p e + k K_i T e after sample k."""
    sim = new_sim(controller)
    sim.setup(0.0, 10.0)
    sim.set(ff_mode=1)
    sim.enter_init()
    K_p, K_i = sim.get("az_K_p", "az_K_i")
    e = 0.01
    sim.set(omega_az=0.1, omega_az_ref=0.1 + e, psi=0.4, theta=0.3, a_B_x=2.0, a_B_y=-1.5, a_B_z=9.81)
    sim.exit_init()
    for k in range(5):
        sim.step(k * T_SAMPLE, T_SAMPLE)
        u_ff_az, u_fb_az, u_az, u_ff_el = sim.get("u_ff_az", "u_fb_az", "u_az", "u_ff_el")
        assert u_ff_az == 0.0, f"u_ff_az = {u_ff_az} after sample {k}: the azimuth has no feedforward"
        assert u_ff_el != 0.0, "the accelerometer input should drive the elevation feedforward"
        want = K_p * e + k * K_i * T_SAMPLE * e
        assert u_fb_az == pytest.approx(want, rel=1e-12), f"u_fb_az after sample {k}: {u_fb_az} vs K_p e + k K_i T e = {want}"
        assert u_az == u_fb_az, f"u_az {u_az} should be the feedback alone, u_fb_az {u_fb_az}"
