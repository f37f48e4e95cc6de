"""The paper-reproduction examples in examples/ run as a user runs them, with their key numbers checked.

Each example's main(argv) is called in-process with --out in a temporary folder (shorter runs where
the example allows); the examples raise ExampleError on a failed check of their own. One test runs
an example as a script to check the exit code and message when the FMUs are missing.
"""

from __future__ import annotations

import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import FMU_DIR, report

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PNG_LIMIT = 100 * 1024


@pytest.fixture(scope="module", autouse=True)
def _examples_on_path():
    for name in ("GimbalPlant", "GimbalController", "GimbalClosedLoop"):
        if not (FMU_DIR / f"{name}.fmu").is_file():
            pytest.fail(f"{FMU_DIR / name}.fmu missing: run `cargo run --release -p build-fmu`", pytrace=False)
    sys.path.insert(0, str(EXAMPLES))
    yield
    sys.path.remove(str(EXAMPLES))


def example(name: str):
    return importlib.import_module(name)


def pngs_ok(out: Path, names: list[str]) -> None:
    for n in names:
        f = out / n
        assert f.is_file(), f"{n} not written"
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{n} is not a PNG"
        assert 5_000 < f.stat().st_size < PNG_LIMIT, f"{n}: {f.stat().st_size} bytes"


def test_friction_curve(tmp_path):
    r = example("friction_curve").main(["--out", str(tmp_path), "--points", "6"])
    report(f"friction_curve: {r['rates']} rates, max rel. error vs eq 13 {r['max_rel_error']:.1e}")
    assert r["rates"] == 12
    assert r["max_rel_error"] <= 0.005
    assert r["T_at_1e-3"] == pytest.approx(0.03 + 0.0364 * 0.99960008 + 0.0644e-3, rel=1e-4)
    assert r["T_at_2"] == pytest.approx(0.03 + 0.0644 * 2, rel=1e-4)
    pngs_ok(tmp_path, ["friction_curve.png"])
    assert (tmp_path / "friction_curve.csv").read_text().count("\n") == 13


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    out = tmp_path_factory.mktemp("identify")
    r = example("identify_unbalance").main(["--out", str(out), "--turns", "1.5"])
    return out, r


def test_identify_unbalance(identified):
    out, r = identified
    report(f"identify_unbalance: A {r['A']:.5f} V ({r['A_rel_error']:+.1e}), B {r['B']:.5f} V "
           f"({r['B_rel_error']:+.1e}), C {r['C']:.4f} V, u_fb_el p-p drop {r['ptp_drop']:.2%}")
    assert r["A_true"] == pytest.approx(3.4197, abs=1e-4) and r["B_true"] == pytest.approx(1.7098, abs=1e-4)
    assert abs(r["A_rel_error"]) < 0.01 and abs(r["B_rel_error"]) < 0.01
    assert r["C"] == pytest.approx(2.548, abs=0.01)
    assert r["ptp_drop"] > 0.90
    data = json.loads((out / "identified_unbalance.json").read_text())
    assert data["parameters"] == {"ff_el_A": r["A"], "ff_el_B": r["B"]}
    assert r["ssv_params"] == data["parameters"] and r["ssv_rerun_diff"] == 0.0
    assert r["controller_u_ff_el"] == pytest.approx(r["controller_u_ff_el_expected"], abs=1e-9)
    assert "http://ssp-standard.org/SSP1/SystemStructureParameterValues" in (out / "identified_unbalance.ssv").read_text()
    pngs_ok(out, ["fig7_right_fit.png", "fig3_8_voltage.png"])


def test_vibration_rejection_with_identified_params(identified, tmp_path):
    ident_out, ident = identified
    r = example("vibration_rejection").main(["--out", str(tmp_path), "--params", str(ident_out / "identified_unbalance.ssv")])
    report(f"vibration_rejection (0.5 ms hold, identified A, B): ff_mode 1 {r['mode1_db']:.1f} dB, "
           f"2 {r['mode2_db']:.1f} dB, 3 {r['mode3_db']:.1f} dB")
    assert r["A"] == ident["A"] and r["B"] == ident["B"]
    assert r["mode1_db"] >= 15.0 and r["best_db"] >= 30.0
    # The FMU at 0.5 ms hold: about 20.5 dB (eq 21) and 36.6 dB (prediction).
    assert r["mode1_db"] == pytest.approx(20.5, abs=1.0)
    assert r["mode3_db"] == pytest.approx(36.6, abs=1.5)
    assert r["rms_off"] == pytest.approx(1.393e-2, rel=0.02)
    db = {(row["variant"], row["ff_mode"]): row["attenuation_db"] for row in r["table"]}
    base = r["base_variant"]
    assert base == "A, B from --params"
    for mode in (1, 2, 3):
        assert db[(base, mode)] > db[("A, B 10 % too large", mode)] > db[("A, B 30 % too large", mode)]
        assert db[("one-sample computation delay", mode)] < db[(base, mode)]
    assert len(r["table"]) == 16
    pngs_ok(tmp_path, ["fig10_rate_error.png", "attenuation_vs_frequency.png"])
    assert (tmp_path / "vibration_rejection.csv").is_file() and (tmp_path / "vibration_rejection.txt").is_file()


def test_cosimulation(tmp_path):
    r = example("cosimulation").main(["--out", str(tmp_path)])
    report(f"cosimulation: Gauss-Seidel 5 ms {r['gs_5ms_max_diff']:.1e}, Jacobi {r['jacobi_5ms_max_diff']:.1e} rad/s "
           f"(RMS {r['rms_closed_loop_5ms']:.2e} -> {r['rms_jacobi_5ms']:.2e}), GS 10 / 20 ms "
           f"{r['gs_10ms_max_diff']:.1e} / {r['gs_20ms_max_diff']:.1e}")
    assert r["connections_to_plant"] == ["u_az", "u_el"]
    assert sorted(r["connections_to_controller"]) == ["omega_az", "omega_el", "omega_los_xel", "psi", "theta"]
    assert r["gs_5ms_max_diff"] <= 1e-9
    assert r["jacobi_5ms_max_diff"] > 1e-4 and r["rms_jacobi_5ms"] > 2 * r["rms_closed_loop_5ms"]
    assert r["jacobi_vs_computation_delay"] <= 1e-8
    assert r["gs_10ms_max_diff"] > 1e-6 and r["gs_20ms_max_diff"] > r["gs_10ms_max_diff"]
    pngs_ok(tmp_path, ["cosimulation.png"])


def test_adaptive_feedforward(tmp_path):
    r = example("adaptive_feedforward").main(["--out", str(tmp_path)])
    report(f"adaptive_feedforward (0.5 ms hold): worst shortfall against the exact coefficients "
           f"{r['el_worst_shortfall_db']:.2f} dB (modes 1-3, from +30 % and zero); azimuth from zero "
           f">= {r['az_min_db']:.1f} dB")
    # Every mode within 1 dB of its exact-coefficient rejection (the example checks it too), and
    # the exact-coefficient figures of the FMU at 0.5 ms hold: 18.8, 20.1, 34.6 dB.
    assert r["el_worst_shortfall_db"] < 1.0
    for mode, exact in ((1, 18.8), (2, 20.1), (3, 34.6)):
        assert r[f"el_mode{mode}_exact_db"] == pytest.approx(exact, abs=0.5)
    # From zero, the estimates approach the plant's eq 17 coefficients (erratum: A = m_E g r_Ez R/k_t).
    assert r["el_A_hat_zero_mode1"] == pytest.approx(r["el_A"], rel=0.03)
    assert r["el_B_hat_zero_mode1"] == pytest.approx(r["el_B"], rel=0.03)
    # Azimuth: >= 20 dB at every elevation angle; at a fixed angle the acting combinations of the
    # eq 7 mass moments, p_x(theta) and P_y, come within 3 % of the plant's.
    assert r["az_min_db"] >= 20.0
    for theta in (-0.6, 0.0, 0.5, 1.2):
        assert r[f"az_theta{theta}_p_x_error"] < 0.03 and r[f"az_theta{theta}_P_y_error"] < 0.03, theta
    pngs_ok(tmp_path, ["adaptive_convergence.png", "adaptive_azimuth.png"])
    assert (tmp_path / "adaptive_feedforward.txt").read_text().count("\n") == 2 + 9 + 4


def test_benchmark_completes(tmp_path):
    r = example("benchmark").main(["--out", str(tmp_path), "--seconds", "10", "--repeats", "1", "--native-repeats", "2"])
    report(f"benchmark (10 s, 1 repeat, {r['machine']}): fmpy {r['fmpy_rtf']:.0f}x real time, native "
           f"{r['native_rtf']:.0f}x, FMU share of fmpy wall {r['share_native_over_fmpy']:.0%}")
    assert r["steps"] == 2000
    for k in ("fmpy_wall_s", "native_loop_s", "native_total_s", "timed_wall_s"):
        assert r[k] > 0
    assert r["rms_rel_diff"] < 1e-6
    assert r["fmi_calls"]["fmi2DoStep"] == 2000
    # The naive RK4 peer ran at both steps; at 0.5 ms its own rate error is below the FMU's
    # (about 1e-8 rad/s at rtol 1e-6), which README's performance section says.
    assert set(r["peer"]) == {"rk4_10us", "rk4_500us"}
    assert all(v["loop_s"] > 0 for v in r["peer"].values())
    assert r["peer"]["rk4_500us"]["rate_error"] < 1e-8
    text = (tmp_path / "benchmark.txt").read_text()
    assert "real_time_factor" in text and "share of fmpy's wall time" in text
    pngs_ok(tmp_path, ["benchmark.png"])


def test_native_loop_chirp_is_the_scenario_chirp(tmp_path):
    """examples/native_loop.c stays free of dependencies, so it has the paper's chirp in C: its
    paper_chirp() gives gimbal_sweep.scenario.chirp's values (to rounding: t^2 is t * t in C)."""
    import shutil

    from gimbal_sweep.scenario import chirp
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (Debian: apt-get install gcc)")
    probe = tmp_path / "chirp_probe.c"
    probe.write_text(f'#define main native_loop_main\n#include "{EXAMPLES / "native_loop.c"}"\n#undef main\n'
                     "int main(void) { for (int k = 0; k <= 4000; k++) printf(\"%a\\n\", paper_chirp(k * 0.0025, 7.5));"
                     " return 0; }\n")
    exe = tmp_path / "chirp_probe"
    subprocess.run([cc, "-O2", "-o", str(exe), str(probe), "-lm", "-ldl"], check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    got = np.array([float.fromhex(x) for x in out])
    want = chirp(np.arange(4001) * 0.0025, 7.5)
    assert len(got) == 4001
    assert np.max(np.abs(got - want)) <= 1e-12, f"C and Python chirps differ by up to {np.max(np.abs(got - want)):.2e}"


def test_one_rule_finds_the_fmus(tmp_path):
    """gimbal_sweep.fmus.fmu_dir (the examples', the study tool's and the suite's): GIMBAL_FMU_DIR,
    else CARGO_TARGET_DIR/fmu, else the target directory `cargo metadata` names, asked in the
    repository whatever the working directory."""
    repo = EXAMPLES.parent

    def rule(cwd, **env):
        base = {k: v for k, v in __import__("os").environ.items() if k not in ("GIMBAL_FMU_DIR", "CARGO_TARGET_DIR")}
        r = subprocess.run([sys.executable, "-c", "from gimbal_sweep.fmus import fmu_dir; print(fmu_dir())"],
                           capture_output=True, text=True, timeout=120, cwd=cwd, env={**base, **env}, check=True)
        return Path(r.stdout.strip())

    assert rule(tmp_path, GIMBAL_FMU_DIR=str(tmp_path / "a"), CARGO_TARGET_DIR=str(tmp_path / "b")) == tmp_path / "a"
    assert rule(tmp_path, CARGO_TARGET_DIR=str(tmp_path / "b")) == tmp_path / "b" / "fmu"
    meta = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"], cwd=repo,
                          capture_output=True, text=True, timeout=120, check=True).stdout
    # asked in the repository the package belongs to, wherever the command runs
    assert rule(tmp_path) == Path(json.loads(meta)["target_directory"]) / "fmu"


def test_missing_fmu_message(tmp_path):
    r = subprocess.run([sys.executable, str(EXAMPLES / "friction_curve.py"), "--fmu-dir", str(tmp_path),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r
    assert "cargo run --release -p build-fmu" in r.stderr and "GimbalClosedLoop.fmu not found" in r.stderr


def test_helicopter(tmp_path):
    r = example("helicopter").main(["--out", str(tmp_path), "--stop", "4"])
    report(f"helicopter: RMS omega_los_el off {r['rms_off']:.3e}, on {r['rms_on']:.3e} rad/s "
           f"(balanced plant {r['rms_no_unbalance']:.3e}), improvement {r['improvement']:.3f}x "
           f"(expected >= {r['expected_improvement']:.3f}x); {r['vibration_hz']:.1f} Hz line off {r['line_off']:.2e}, "
           f"on {r['line_on']:.2e} rad/s; alone {r['line_measured']:.3e} vs linear loop {r['line_expected']:.3e} rad/s")
    assert r["vibration_hz"] == pytest.approx(21.2)
    # eq 6 at theta = 0 with 0.3 g vertical at the mount: |T| = m_E r_Ex a_z = 3 kg * 1 mm * 2.943 m/s2.
    assert r["line_torque"] == pytest.approx(3 * 0.001 * 0.3 * 9.81, rel=1e-12)
    # The rate error the sampled PI loop leaves at 21.2 Hz: |T| / |J s + k_t (k_e + K ZOH) / (L s + R)|.
    assert r["line_measured"] == pytest.approx(r["line_expected"], rel=0.05)
    # By hand, continuous: the hold as half a sample's delay, L/R (0.4 ms) neglected, the paper's plant.
    w = 2 * np.pi * 21.2
    loop = 0.284 / 16.5 * (0.284 + (168.77994750050905 + 2120.951372563481 / (1j * w)) * np.exp(-1j * w * 0.0025))
    assert r["line_expected"] == pytest.approx(r["line_torque"] / abs(1j * w * 0.0455 + loop), rel=0.05)
    assert r["line_off"] / r["line_on"] >= 5
    assert r["rms_on"] == pytest.approx(r["rms_no_unbalance"], rel=0.02)
    assert r["expected_improvement"] <= r["improvement"] <= 1.02 * r["rms_off"] / r["rms_no_unbalance"]
    assert r["improvement"] > 1.0
    # The azimuth carries no unbalance (r_A = 0): the feedforward leaves its LOS rate alone.
    assert r["xel_on"] == pytest.approx(r["xel_off"], rel=0.02)
    # The bus: E_bus is the integral of P_bus, P_bus the contract's formula, the drives draw power.
    for label, pw in r["power"].items():
        report(f"helicopter bus, ff {label}: mean P_bus {pw['mean']:.3f} W, E_bus {pw['energy']:.4f} J "
               f"(trapezoid {pw['trapezoid']:.4f} J)")
        assert pw["energy"] == pytest.approx(pw["trapezoid"], rel=0.01)
        assert pw["formula_error"] <= 1e-9 * max(1.0, pw["mean"])
        assert pw["mean"] > 0
    # The two-body gimbal in the same hover: the coupling terms are products of rates (the base's
    # wander, tens of mrad/s, and the LOS's), so they shift the LOS rates by a few percent of
    # them at most, yet they act.
    for name, rb in r["rigid_body"].items():
        report(f"helicopter, rigid_body on: {name} RMS {rb['rigid']:.3e} against {rb['per_axis']:.3e} rad/s "
               f"per axis, difference RMS {rb['difference']:.3e} rad/s")
        assert 0 < rb["difference"] < 0.05 * rb["per_axis"]
    for label, (azimuth_frame, payload) in r["gyros"].items():
        report(f"helicopter, omega_los_xel RMS {label}: gyro on the azimuth frame {azimuth_frame:.3e}, "
               f"on the payload {payload:.3e} rad/s ({azimuth_frame / payload:.1f}x)")
    assert r["gyros"]["0.6 rad down"][0] >= 2 * r["gyros"]["0.6 rad down"][1]
    pngs_ok(tmp_path, ["helicopter_los_rates.png", "helicopter_rigid_body.png"])


def test_helicopter_flight_is_consistent():
    """The synthetic hover: ac_dw is the derivative of ac_w, the specific force is gravity alone
    (|f| = g), and integrating the Euler kinematics from the body rates gives back the attitude."""
    heli = example("helicopter")
    g = 9.81
    t = np.arange(0, 10, 1e-3)
    m = heli.hover(t, g)
    for x in "xyz":
        dw = np.gradient(m[f"ac_w_{x}"], t)
        assert np.max(np.abs(dw[1:-1] - m[f"ac_dw_{x}"][1:-1])) < 1e-4 * np.max(np.abs(m[f"ac_dw_{x}"]))
    f = np.sqrt(m["ac_f_x"] ** 2 + m["ac_f_y"] ** 2 + m["ac_f_z"] ** 2)
    assert np.max(np.abs(f - g)) < 1e-12
    (phi, _, _), (th, _, _), (psi, _, _) = heli.euler(t)
    assert 1.5 < np.degrees(np.max(np.abs(phi))) < 6 and 1.5 < np.degrees(np.max(np.abs(psi))) < 6
    # Z-Y-X Euler rates from p, q, r, integrated (trapezoid) from the true start.
    p, q, r = m["ac_w_x"], m["ac_w_y"], m["ac_w_z"]
    dphi = p + np.tan(th) * (q * np.sin(phi) + r * np.cos(phi))
    dth = q * np.cos(phi) - r * np.sin(phi)
    dpsi = (q * np.sin(phi) + r * np.cos(phi)) / np.cos(th)
    for angle, rate in ((phi, dphi), (th, dth), (psi, dpsi)):
        integrated = angle[0] + np.concatenate([[0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
        assert np.max(np.abs(integrated - angle)) < 1e-6
    # The 4-per-rev at the mount: 4 blades x 5.3 Hz, 0.3 g vertical.
    v = heli.rotor(t, g)
    assert np.max(np.abs(v["mount_f_z"])) == pytest.approx(0.3 * g, rel=1e-3)


def test_orbit(tmp_path):
    r = example("orbit").main(["--out", str(tmp_path), "--stop", "8"])
    report(f"orbit: point_error after the 3 s acquisition {r['rms']:.2e} rad RMS, {r['peak']:.2e} rad peak "
           f"(from the flight's truth {r['true_rms']:.2e}, {r['true_peak']:.2e}); mean range {r['range']:.0f} m")
    # The goal (checked inside too), and the two measurements of one error.
    assert r["rms"] <= 1e-3 and r["peak"] <= 5e-3
    assert abs(r["true_rms"] - r["rms"]) <= 0.1 * r["rms"] + 1e-7
    # The slant range from 300 m up at 1500 m (the sight 2 m ahead, 1 m below the reference point).
    assert r["range"] == pytest.approx(math.hypot(1500.0, 299.0), rel=2e-3)
    pngs_ok(tmp_path, ["orbit.png"])
