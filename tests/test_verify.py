"""`build-fmu verify FILE.fmu...` (build-fmu/src/verify.rs): every FMU as built passes every check,
and a tampered copy fails with a line that names what was changed, with exit status 1: one flipped
bit in a binary, a removed platform, an edited modelDescription, an SBOM that names another
version (of a crate, and of the FMU).
"""

from __future__ import annotations

import json
import subprocess
import zipfile
from pathlib import Path

import pytest

from fmi3_helpers import fmu3_path
from fmu_helpers import FMU_NAMES, REPO_ROOT, fmu_path, report

SBOM = "documentation/sbom.cdx.json"


def verify(*paths: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["cargo", "run", "--release", "--quiet", "--locked", "-p", "build-fmu", "--", "verify",
                           *map(str, paths)], cwd=REPO_ROOT, capture_output=True, text=True, timeout=1800,
                          stdin=subprocess.DEVNULL)


def tampered(source: Path, target: Path, change) -> Path:
    """A copy of the FMU `source` at `target` whose files `change(name, bytes)` rewrites (None
    drops the file)."""
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for info in z.infolist():
            data = change(info.filename, z.read(info))
            if data is not None:
                out.writestr(info, data)
    return target


def failures(run: subprocess.CompletedProcess) -> list[str]:
    return [ln for ln in run.stdout.splitlines() if ln.startswith("FAIL")]


def first_binary(path: Path) -> str:
    return next(n for n in zipfile.ZipFile(path).namelist() if n.startswith("binaries/"))


@pytest.fixture(scope="module")
def plant() -> Path:
    return fmu_path("GimbalPlant")


def test_every_fmu_as_built_passes_every_check():
    paths = [fmu_path(n) for n in FMU_NAMES] + [fmu3_path(n) for n in FMU_NAMES]
    run = verify(*paths)
    lines = run.stdout.splitlines()
    assert run.returncode == 0 and not failures(run), run.stdout + run.stderr
    for path in paths:
        checks = [ln for ln in lines if f" {path}: " in ln]
        binaries = [n for n in zipfile.ZipFile(path).namelist() if n.startswith("binaries/")]
        # unzip, the identity, the SBOM, its four FMU fields, then two lines per binary
        assert len(checks) >= 7 + 2 * len(binaries), "\n".join(checks)
    report(f"build-fmu verify: {len(paths)} FMUs, {len(lines)} checks, all ok")


def test_a_flipped_bit_in_a_binary_fails_its_hash(plant, tmp_path):
    binary = first_binary(plant)

    def flip(name, data):
        if name != binary:
            return data
        data = bytearray(data)
        data[len(data) // 2] ^= 0x10
        return bytes(data)

    run = verify(tampered(plant, tmp_path / plant.name, flip))
    assert run.returncode == 1, run.stdout
    assert any(binary in ln and "where the SBOM says" in ln for ln in failures(run)), run.stdout


def test_a_removed_platform_fails(plant, tmp_path):
    binary = first_binary(plant)
    run = verify(tampered(plant, tmp_path / plant.name, lambda n, d: None if n == binary else d))
    assert run.returncode == 1, run.stdout
    assert any(binary in ln and "the FMU does not have it" in ln for ln in failures(run)), run.stdout


def test_an_edited_model_description_fails_its_guid(plant, tmp_path):
    def edit(name, data):
        if name != "modelDescription.xml":
            return data
        edited = data.replace(b'causality="parameter"', b'causality="input"', 1)
        assert edited != data
        return edited

    run = verify(tampered(plant, tmp_path / plant.name, edit))
    assert run.returncode == 1, run.stdout
    assert any("modelDescription.xml hashes to its guid" in ln and "was changed" in ln
               for ln in failures(run)), run.stdout


def test_an_sbom_that_names_another_crate_version_fails(plant, tmp_path):
    def another_version(name, data):
        if name != SBOM:
            return data
        sbom = json.loads(data)
        crate = next(c for c in sbom["components"] if c.get("purl", "").startswith("pkg:cargo/nalgebra@"))
        crate["version"] += "-tampered"
        return json.dumps(sbom).encode()

    run = verify(tampered(plant, tmp_path / plant.name, another_version))
    assert run.returncode == 1, run.stdout
    assert any(".dep-v0" in ln and "-tampered" in ln for ln in failures(run)), run.stdout


def test_an_sbom_that_names_another_fmu_version_fails(plant, tmp_path):
    def another_version(name, data):
        if name != SBOM:
            return data
        sbom = json.loads(data)
        sbom["metadata"]["component"]["version"] = "9.9.9"
        return json.dumps(sbom).encode()

    run = verify(tampered(plant, tmp_path / plant.name, another_version))
    assert run.returncode == 1, run.stdout
    assert any("FMU version" in ln and "9.9.9" in ln for ln in failures(run)), run.stdout


def test_a_file_that_is_no_fmu_fails_with_a_reason(tmp_path):
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"not a zip")
    run = verify(junk)
    assert run.returncode == 1 and "not a zip archive" in run.stdout, run.stdout
