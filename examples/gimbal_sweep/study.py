"""The study file: fixed values, grid axes and random distributions, expanded into runs.

    [study]          name (default: the file's stem), description, seed, samples
    [scenario]       kind = "chirp" | "sine" | "csv" and its fields (scenario.py)
    [parameters]     fixed values: any parameter or constant input of GimbalClosedLoop.fmu
    [grid]           axes, crossed in file order (first axis outermost):
                       name = [v1, v2, ...] | {linspace = [a, b, n]} | {geomspace = [a, b, n]}
    [random]         draws for every grid point, `samples` per point, from numpy's
                     default_rng(seed), variable by variable in file order:
                       name = {dist = "normal", mean, std} | {dist = "uniform", low, high}
                            | {dist = "lognormal", median, sigma} | {dist = "choice", values = [...]}
    [figures]        heatmap = [x, y], facet = name, metric (default "attenuation_db"), histogram

A name is an FMU variable (a parameter or an input held constant over the run, e.g.
omega_el_ref) or `scenario.FIELD` (written as a dotted key, e.g. `scenario.frequency = [1, 2]`).
Values outside an FMU variable's range are not refused here: the FMU refuses them, and the run is
recorded as failed with the FMU's message.

Every run has a key: the SHA-256 (16 hex digits) of the values it sets that differ from the FMU's
start values, and of its scenario. Equal keys are the same simulation; resume matches on keys.

Attenuation needs the same run with the feedforward off. Its reference configuration is the run
with ff_mode = 0 and the settings that only the feedforward reads (FEEDFORWARD_ONLY) back at
their start values: every run that differs only in feedforward settings shares one reference,
which is therefore simulated once (a study run with ff_mode = 0 is its own reference).
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import StudyError
from . import metrics as m
from . import scenario as sc

# Read by the controller only when ff_mode > 0 (fmu/CONTRACT.md, GimbalClosedLoop documentation):
# eq 17's A, B for eq 21, the armature lead and derivative filter of modes 2 and 3, and the
# azimuth feedforward's eq 7 coefficients and armature lead (FMUs without them ignore the names).
FEEDFORWARD_ONLY = ("ff_el_A", "ff_el_B", "ff_tau_e", "ff_cutoff",
                    "ff_az_P_x0", "ff_az_P_xc", "ff_az_P_xs", "ff_az_P_y", "ff_az_tau_e")
SCENARIO = "scenario"
SECTIONS = {"study", "scenario", "parameters", "grid", "random", "figures"}
DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high"),
                 "lognormal": ("median", "sigma"), "choice": ("values",)}


@dataclass
class Run:
    """One simulation: what it sets on the FMU and how its scenario differs from the study's."""
    key: str
    settings: dict
    scenario: dict
    index: int | None = None   # position in the study (None: only a reference of study runs)
    reference: str = ""        # key of its feedforward-off run


@dataclass
class Study:
    name: str
    path: Path
    description: str
    scenario: dict
    fixed: dict
    axes: list[tuple[str, list]]
    random: dict
    samples: int
    seed: int
    figures: dict
    variables: dict = field(repr=False)

    # -- runs
    def runs(self) -> list[Run]:
        """The study's runs, in order (grid points outermost, then the Monte Carlo samples)."""
        points = list(itertools.product(*[vals for _, vals in self.axes])) or [()]
        n_samples = self.samples if self.random else 1
        draws = self._draws(len(points) * n_samples)
        out = []
        for p, values in enumerate(points):
            for s in range(n_samples):
                i = p * n_samples + s
                chosen = dict(self.fixed)
                chosen.update(zip([a for a, _ in self.axes], values))
                chosen.update({name: d[i] for name, d in draws.items()})
                out.append(self._run(chosen, index=i))
        return out

    def simulations(self, runs: list[Run]) -> dict[str, Run]:
        """Every simulation the runs need, by key: each distinct run once (two runs with equal
        settings and scenario are one simulation) and each reference that is not a run itself."""
        sims: dict[str, Run] = {}
        for r in runs:
            sims.setdefault(r.key, r)
        for r in runs:
            if r.reference not in sims:
                sims[r.reference] = Run(key=r.reference, settings=self._off(r.settings), scenario=r.scenario,
                                        reference=r.reference)
        return sims

    def _run(self, chosen: dict, index: int) -> Run:
        settings = {k: v for k, v in chosen.items() if not k.startswith(SCENARIO + ".")}
        scn_over = {k[len(SCENARIO) + 1:]: v for k, v in chosen.items() if k.startswith(SCENARIO + ".")}
        scn_over = {k: v for k, v in scn_over.items() if v != self.scenario[k]}
        sc.check({**self.scenario, **scn_over})
        settings = self._non_default(settings)
        scn_id = {**scenario_identity(self.scenario), **scn_over}
        return Run(key=run_key(settings, scn_id), settings=settings, scenario=scn_over, index=index,
                   reference=run_key(self._off(settings), scn_id))

    def _off(self, settings: dict) -> dict:
        """The feedforward-off configuration of settings."""
        off = {k: v for k, v in settings.items() if k not in FEEDFORWARD_ONLY}
        off["ff_mode"] = 0
        return self._non_default(off)

    def _non_default(self, settings: dict) -> dict:
        return {k: v for k, v in settings.items() if v != self.default(k)}

    def _draws(self, n: int) -> dict[str, list]:
        rng = np.random.default_rng(self.seed)
        out = {}
        for name, d in self.random.items():
            kind = d["dist"]
            if kind == "normal":
                x = rng.normal(d["mean"], d["std"], n)
            elif kind == "uniform":
                x = rng.uniform(d["low"], d["high"], n)
            elif kind == "lognormal":
                x = d["median"] * np.exp(rng.normal(0.0, d["sigma"], n))
            else:
                x = [d["values"][j] for j in rng.integers(0, len(d["values"]), n)]
            out[name] = [self.coerce(name, v, "random") for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
        return out

    # -- variables
    def default(self, name: str):
        return self.variables[name]["start"]

    def coerce(self, name: str, value, where: str):
        """value as the variable's type (a scenario field keeps its own)."""
        if name.startswith(SCENARIO + "."):
            return value
        typ = self.variables[name]["type"]
        if typ == "Boolean":
            if not isinstance(value, bool):
                raise StudyError(f"[{where}] {name} is Boolean: use true / false, not {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise StudyError(f"[{where}] {name} is {typ}: {value!r} is not a number")
        if typ == "Integer":
            if not float(value).is_integer():
                raise StudyError(f"[{where}] {name} is Integer: {value!r} is not a whole number")
            return int(value)
        return float(value)

    def parameter_columns(self, run: Run) -> dict:
        """The full parameter set of a run: every parameter and constant input of the FMU (start
        value unless the run sets it) and every scenario field, as `scenario.FIELD`."""
        values = {n: run.settings.get(n, v["start"]) for n, v in self.variables.items()}
        scn = {**scenario_identity(self.scenario), **run.scenario}
        values.update({f"{SCENARIO}.{k}": v for k, v in scn.items()})
        return values

    def axis_names(self) -> list[str]:
        return [a for a, _ in self.axes] + list(self.random)


def scenario_identity(scn: dict) -> dict:
    """The scenario's fields without the CSV data (its SHA-256 stands for it)."""
    return {k: v for k, v in scn.items() if k != "csv_data"}


def run_key(settings: dict, scenario: dict) -> str:
    text = json.dumps({"settings": settings, "scenario": scenario}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------- loading

def load(path: Path, model_description) -> Study:
    """Read and check a study file against the FMU's modelDescription (fmpy)."""
    path = Path(path)
    if not path.is_file():
        raise StudyError(f"study file {path} not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{path} is not valid TOML: {e}") from e
    unknown = sorted(set(data) - SECTIONS)
    if unknown:
        raise StudyError(f"{path}: unknown section(s) {unknown}; sections are {sorted(SECTIONS)}")
    head = data.get("study", {})
    scn = sc.normalize(data.get("scenario", {}), path.parent)
    variables = settable_variables(model_description, driven=_driven(scn))
    study = Study(name=str(head.get("name", path.stem)), path=path, description=str(head.get("description", "")),
                  scenario=scn, fixed={}, axes=[], random={}, samples=int(head.get("samples", 0)),
                  seed=int(head.get("seed", 0)), figures=dict(data.get("figures", {})), variables=variables)
    extra = sorted(set(head) - {"name", "description", "seed", "samples"})
    if extra:
        raise StudyError(f"[study] has no field(s) {extra}: its fields are name, description, seed, samples")

    def names_of(section: str) -> list[tuple[str, object]]:
        out = []
        for k, v in data.get(section, {}).items():
            if k == SCENARIO:
                if not isinstance(v, dict):
                    raise StudyError(f"[{section}] scenario must be a table: write scenario.FIELD = ...")
                fields = [x for x in scn if x not in ("kind", "csv_data", "csv_sha256")]
                for f, fv in v.items():
                    if f not in fields:
                        raise StudyError(f"[{section}] scenario.{f}: the {scn['kind']!r} scenario has no such "
                                         f"field; it has {', '.join(fields)}")
                    out.append((f"{SCENARIO}.{f}", fv))
            else:
                _check_name(k, variables, model_description, section)
                out.append((k, v))
        return out

    for name, value in names_of("parameters"):
        if name.startswith(SCENARIO + "."):
            raise StudyError(f"[parameters] {name}: set scenario fields in [scenario]")
        study.fixed[name] = study.coerce(name, value, "parameters")
    for name, spec in names_of("grid"):
        values = [study.coerce(name, v, "grid") for v in _axis_values(name, spec)]
        if name.startswith(SCENARIO + "."):
            for v in values:
                sc.check({**scn, name[len(SCENARIO) + 1:]: v})
        study.axes.append((name, values))
    for name, spec in names_of("random"):
        study.random[name] = _distribution(name, spec, study.variables.get(name, {}).get("type", "Real"))
    seen = [a for a, _ in study.axes] + list(study.random)
    dup = sorted({n for n in seen if seen.count(n) > 1})
    if dup:
        raise StudyError(f"{dup} appear both in [grid] and [random]: give each name one role")
    if study.random and study.samples < 1:
        raise StudyError("[random] needs [study] samples = N (draws per grid point)")
    if study.samples and not study.random:
        raise StudyError("[study] samples is set but [random] is empty: add distributions or drop samples")
    _check_figures(study)
    return study


def _check_figures(study: Study) -> None:
    cfg = study.figures
    extra = sorted(set(cfg) - {"heatmap", "facet", "metric", "histogram"})
    if extra:
        raise StudyError(f"[figures] has no field(s) {extra}: its fields are heatmap, facet, metric, histogram")
    axes = [n for n, _ in study.axes]
    metrics = ("attenuation_db", *m.COLUMNS)
    for key in ("metric", "histogram"):
        if key in cfg and cfg[key] not in metrics:
            raise StudyError(f"[figures] {key} = {cfg[key]!r}: a metric is one of {', '.join(metrics)}")
    if "heatmap" in cfg:
        hm = cfg["heatmap"]
        if not (isinstance(hm, list) and len(hm) == 2):
            raise StudyError(f"[figures] heatmap = {hm!r}: name two [grid] axes, [x, y]")
        for a in [*hm, *([cfg["facet"]] if "facet" in cfg else [])]:
            if a not in axes:
                raise StudyError(f"[figures] {a!r} is not a [grid] axis (axes: {', '.join(axes) or 'none'})")
    elif "facet" in cfg:
        raise StudyError("[figures] facet splits the heatmap: set heatmap = [x, y] too")


def _driven(scn: dict) -> set[str]:
    return set(sc.signals(scn, np.zeros(1)))


def settable_variables(model_description, driven: set[str]) -> dict:
    """name -> {type, start, causality} of every parameter and every input the scenario does not drive."""
    out = {}
    for v in model_description.modelVariables:
        if v.causality not in ("parameter", "input") or v.name in driven or v.variability == "constant":
            continue
        start = v.start
        if v.type == "Real":
            start = float(start)
        elif v.type == "Integer":
            start = int(start)
        elif v.type == "Boolean":
            start = str(start).lower() in ("true", "1")
        out[v.name] = {"type": v.type, "start": start, "causality": v.causality}
    return out


def _check_name(name: str, variables: dict, model_description, section: str) -> None:
    if name in variables:
        return
    all_vars = {v.name: v for v in model_description.modelVariables}
    if name in all_vars:
        v = all_vars[name]
        why = ("is driven by the scenario" if v.causality == "input"
               else f"is an {v.causality}, not a parameter or input")
        raise StudyError(f"[{section}] {name} {why}")
    close = difflib.get_close_matches(name, list(variables), n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else "; names are in the FMU's documentation/index.html"
    raise StudyError(f"[{section}] {name} is not a variable of {model_description.modelName}{hint}")


def _axis_values(name: str, spec) -> list:
    if isinstance(spec, list):
        if not spec:
            raise StudyError(f"[grid] {name} = []: an axis needs at least one value")
        return spec
    if isinstance(spec, dict) and len(spec) == 1:
        (how, args), = spec.items()
        if how in ("linspace", "geomspace") and isinstance(args, list) and len(args) == 3:
            a, b, n = args
            if not (isinstance(n, int) and n >= 1):
                raise StudyError(f"[grid] {name} = {{{how} = [a, b, n]}}: n must be a whole number >= 1")
            if how == "geomspace" and not (a > 0 and b > 0):
                raise StudyError(f"[grid] {name}: geomspace needs a, b > 0")
            return (np.linspace if how == "linspace" else np.geomspace)(a, b, n).tolist()
    raise StudyError(f"[grid] {name} = {spec!r}: write a list [v1, v2], {{linspace = [a, b, n]}} "
                     "or {geomspace = [a, b, n]}")


def _distribution(name: str, spec, typ: str) -> dict:
    if not isinstance(spec, dict) or spec.get("dist") not in DISTRIBUTIONS:
        raise StudyError(f"[random] {name} = {spec!r}: write {{dist = NAME, ...}} with NAME one of "
                         f"{', '.join(DISTRIBUTIONS)}")
    need = DISTRIBUTIONS[spec["dist"]]
    got = set(spec) - {"dist"}
    if got != set(need):
        raise StudyError(f"[random] {name}: dist = {spec['dist']!r} takes exactly {', '.join(need)} (got {sorted(got)})")
    if spec["dist"] == "choice":
        if not spec["values"]:
            raise StudyError(f"[random] {name}: choice needs at least one value")
    else:
        if typ != "Real":
            raise StudyError(f"[random] {name} is {typ}: use dist = 'choice' with a list of values")
        a, b = (float(spec[k]) for k in need)
        if not (math.isfinite(a) and math.isfinite(b)) or (spec["dist"] == "uniform" and not a < b) or \
                (spec["dist"] in ("normal", "lognormal") and b < 0) or (spec["dist"] == "lognormal" and a <= 0):
            raise StudyError(f"[random] {name}: {spec} is not a valid {spec['dist']} distribution")
    return dict(spec)
