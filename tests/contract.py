"""The interface contract of /work/shared/interface.md ("Names"), written out by hand.

Each entry: name -> (causality, type, unit, start or None). The tests check that every FMU
has every contract variable with this causality, type and unit, and (where the contract gives
one) this start value. Extra variables are allowed ("further variables are welcome").
"""

from __future__ import annotations

# Table I (elevation) defaults; per the contract both axes get them except az_J = 0.08.
TABLE_I = {
    "J": (0.0455, "kg.m2"),
    "k_t": (0.284, "N.m/A"),
    "k_e": (0.284, "V.s/rad"),
    "R": (16.5, "Ohm"),
    "L": (6.3e-3, "H"),
    "T_c": (0.03, "N.m"),
    "T_s": (0.0664, "N.m"),
    "omega_s": (0.05, "rad/s"),
    "sigma_0": (328.0, "N.m/rad"),
    "sigma_1": (2.97, "N.m.s/rad"),
    "sigma_2": (0.0644, "N.m.s/rad"),
}


def _plant():
    v = {}
    for n in ("u_az", "u_el"):
        v[n] = ("input", "Real", "V", None)
    for n, s in (("a_B_x", 0.0), ("a_B_y", 0.0), ("a_B_z", 9.81)):
        v[n] = ("input", "Real", "m/s2", s)
    for n in ("w_B_x", "w_B_y", "w_B_z"):
        v[n] = ("input", "Real", "rad/s", 0.0)
    for n, u in (("psi", "rad"), ("theta", "rad"), ("psi_dot", "rad/s"), ("theta_dot", "rad/s"),
                 ("omega_az", "rad/s"), ("omega_el", "rad/s"), ("i_az", "A"), ("i_el", "A"),
                 ("T_bal_az", "N.m"), ("T_bal_el", "N.m"), ("T_fric_az", "N.m"), ("T_fric_el", "N.m")):
        v[n] = ("output", "Real", u, None)
    for axis in ("az", "el"):
        for p, (start, unit) in TABLE_I.items():
            if axis == "az" and p == "J":
                start = 0.08
            v[f"{axis}_{p}"] = ("parameter", "Real", unit, start)
    for n, s, u in (("m_E", 3.0, "kg"), ("r_E_x", 1e-3, "m"), ("r_E_y", 0.0, "m"), ("r_E_z", 2e-3, "m"),
                    ("m_A", 5.0, "kg"), ("r_A_x", 0.0, "m"), ("r_A_y", 0.0, "m"), ("r_A_z", 0.0, "m"),
                    ("psi_0", 0.0, "rad"), ("theta_0", 0.0, "rad"),
                    ("omega_az_0", 0.0, "rad/s"), ("omega_el_0", 0.0, "rad/s"), ("g", 9.81, "m/s2")):
        v[n] = ("parameter", "Real", u, s)
    return v


def _controller():
    v = {}
    for n, u in (("omega_az", "rad/s"), ("omega_el", "rad/s"), ("psi", "rad"), ("theta", "rad"),
                 ("a_B_x", "m/s2"), ("a_B_y", "m/s2"), ("a_B_z", "m/s2"),
                 ("omega_az_ref", "rad/s"), ("omega_el_ref", "rad/s")):
        v[n] = ("input", "Real", u, None)
    for n in ("u_az", "u_el", "u_ff_az", "u_ff_el", "u_fb_az", "u_fb_el"):
        v[n] = ("output", "Real", "V", None)
    v["T_sample"] = ("parameter", "Real", "s", 0.005)
    v["u_max"] = ("parameter", "Real", "V", 26.0)
    for n in ("el_K_p", "az_K_p"):
        v[n] = ("parameter", "Real", "V.s/rad", None)
    for n in ("el_K_i", "az_K_i"):
        v[n] = ("parameter", "Real", "V/rad", None)
    v["ff_mode"] = ("parameter", "Integer", None, None)
    # ff_el_A / ff_el_B defaults "match the plant's default unbalance": checked in the tests.
    v["ff_el_A"] = ("parameter", "Real", "V", None)
    v["ff_el_B"] = ("parameter", "Real", "V", None)
    v["computation_delay"] = ("parameter", "Boolean", None, False)
    v["g"] = ("parameter", "Real", "m/s2", 9.81)
    return v


PLANT = _plant()
CONTROLLER = _controller()


def _closed_loop():
    v = {}
    for n, u in (("omega_az_ref", "rad/s"), ("omega_el_ref", "rad/s")):
        v[n] = ("input", "Real", u, None)
    for n in ("a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z"):
        v[n] = PLANT[n]
    for src in (PLANT, CONTROLLER):
        for n, spec in src.items():
            if spec[0] in ("output", "parameter"):
                v[n] = spec
    return v


CLOSED_LOOP = _closed_loop()

CONTRACT = {"GimbalPlant": PLANT, "GimbalController": CONTROLLER, "GimbalClosedLoop": CLOSED_LOOP}

# "T_sample and the plant's physical parameters and initial state are fixed once initialization
# ends"; gains, ff_mode, ff_el_A/B and computation_delay are tunable.
TUNABLE = {"el_K_p", "az_K_p", "el_K_i", "az_K_i", "ff_mode", "ff_el_A", "ff_el_B", "computation_delay"}
FIXED = {"T_sample"} | {n for n, s in PLANT.items() if s[0] == "parameter"}


def expected_variability(fmu_name: str, name: str) -> str | None:
    if name in TUNABLE:
        return "tunable"
    if name == "T_sample":
        return "fixed"
    if fmu_name != "GimbalController" and name in FIXED:
        return "fixed"
    return None


def default_ff_coefficients():
    """A = m_E g r_Ez R / k_t, B = m_E g r_Ex R / k_t for the plant's default unbalance (erratum)."""
    m_E, g, r_Ex, r_Ez, R, k_t = 3.0, 9.81, 1e-3, 2e-3, 16.5, 0.284
    return m_E * g * r_Ez * R / k_t, m_E * g * r_Ex * R / k_t


# The 34 functions of the FMI 2.0 Co-Simulation interface (fmi2Functions.h).
FMI2_COMMON = [
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
]
FMI2_CS = [
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep",
    "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
]
FMI2_CS_FUNCTIONS = FMI2_COMMON + FMI2_CS
assert len(FMI2_CS_FUNCTIONS) == 34 and len(set(FMI2_CS_FUNCTIONS)) == 34

ALLOWED_NEEDED = {"libc.so.6", "libm.so.6", "libgcc_s.so.1", "ld-linux-x86-64.so.2",
                  "libpthread.so.0", "libdl.so.2"}
