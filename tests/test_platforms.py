"""The binaries beyond x86_64 Linux and Windows: aarch64 Linux, run; macOS, inspected.

build-fmu's platform table (build-fmu/src/platform.rs) puts into every FMU
- `binaries/aarch64-linux/<id>.so` (FMI 2.0 and 3.0: FMI 2.0 section 2.3 lets vendors name
  platforms beyond linux64, which means x86_64): **run** under qemu-aarch64 by the scripted C
  master tests/c/fmu_script.c, cross-compiled with aarch64-linux-gnu-gcc, with the same calls as
  natively on x86_64 (the lifecycle of every FMU, the paper's chirp through the closed loop, an
  FMU state serialized on one CPU and resumed on the other), in both standards; Reals travel as
  IEEE-754 bits, so the transcripts differ only where the two CPUs' libm (sin, cos, exp) do;
- `binaries/x86_64-darwin/`, `binaries/aarch64-darwin/` (FMI 3.0) and `binaries/darwin64/` (FMI
  2.0, one universal file of both CPUs): no Mac here, so checked with LLVM's Mach-O tools.

tests/run sets GIMBAL_REQUIRE_PLATFORMS=1: a missing binary or tool then fails instead of
skipping, so CI always checks every platform.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from contract import ALLOWED_NEEDED, FMI2_CS_FUNCTIONS
from fmi3_helpers import fmu3_path
from fmu_helpers import FMU_NAMES, PAPER_STOP, TESTS_DIR, report
from test_packaging import FMI2_ME_ONLY, GLIBC_BASELINE
from test_windows import H, TOL, check_chirp_runs_agree, chirp_script, compare, lifecycle_script, values

REQUIRED = os.environ.get("GIMBAL_REQUIRE_PLATFORMS") == "1"
ARM_CC = "aarch64-linux-gnu-gcc"
# The sysroot of Debian's libc6-dev-arm64-cross, where qemu-aarch64 finds the dynamic loader.
ARM_SYSROOT = "/usr/aarch64-linux-gnu"
ARM_NEEDED = (ALLOWED_NEEDED - {"ld-linux-x86-64.so.2"}) | {"ld-linux-aarch64.so.1"}
STANDARDS = ("2.0", "3.0")
FMI2_FUNCTIONS = set(FMI2_CS_FUNCTIONS) | set(FMI2_ME_ONLY)


def unavailable(why: str):
    """Fail where every platform is required (tests/run), skip with the reason elsewhere."""
    if REQUIRED:
        pytest.fail(f"{why} (GIMBAL_REQUIRE_PLATFORMS=1: tests/run checks every platform)", pytrace=False)
    pytest.skip(why)


def fmu_file(standard: str, name: str) -> Path:
    from fmu_helpers import fmu_path
    return fmu_path(name) if standard == "2.0" else fmu3_path(name)


def binary(standard: str, name: str, folder: str, ext: str, into: Path) -> Path:
    """binaries/<folder>/<id>.<ext> of one FMU, extracted into `into`."""
    path = fmu_file(standard, name)
    entry = f"binaries/{folder}/{name}.{ext}"
    with zipfile.ZipFile(path) as z:
        if entry not in z.namelist():
            unavailable(f"{path.name} (FMI {standard}) carries no {entry}: build-fmu found no toolchain for it "
                        f"(its stderr says why; `cargo run --release -p build-fmu -- --platforms all` insists)")
        out = into / f"fmi{standard[0]}-{folder}-{name}.{ext}"
        out.write_bytes(z.read(entry))
    return out


def test_every_fmu_carries_every_platform():
    """FMI 3.0: the five tuples; FMI 2.0: linux64, aarch64-linux, win64 and darwin64 (one universal
    library), never an ARM library in linux64."""
    expected = {"2.0": ["aarch64-linux/{id}.so", "darwin64/{id}.dylib", "linux64/{id}.so", "win64/{id}.dll"],
                "3.0": ["aarch64-darwin/{id}.dylib", "aarch64-linux/{id}.so", "x86_64-darwin/{id}.dylib",
                        "x86_64-linux/{id}.so", "x86_64-windows/{id}.dll"]}
    for standard, layout in expected.items():
        for name in FMU_NAMES:
            names = sorted(n for n in zipfile.ZipFile(fmu_file(standard, name)).namelist()
                           if n.startswith("binaries/"))
            want = ["binaries/" + f.format(id=name) for f in layout]
            if names != want:
                missing = sorted(set(want) - set(names))
                if missing and set(names) < set(want):
                    unavailable(f"{name} (FMI {standard}) lacks {missing}: build-fmu found no toolchain for them")
                assert names == want, f"{name} (FMI {standard}): {names}"


# --------------------------------------------------------------------------- aarch64 Linux

def readelf(*args) -> str:
    return subprocess.run(["readelf", *args], capture_output=True, text=True, check=True).stdout


@pytest.mark.parametrize("standard", STANDARDS)
def test_aarch64_library_is_an_arm_elf_with_the_fmi_exports_and_old_glibc(standard, tmp_path):
    expected = FMI2_FUNCTIONS if standard == "2.0" else None
    for name in FMU_NAMES:
        lib = binary(standard, name, "aarch64-linux", "so", tmp_path)
        header = readelf("-h", str(lib))
        assert re.search(r"Machine:\s+AArch64", header) and "DYN" in header, header
        symbols = readelf("--dyn-syms", "-W", str(lib))
        exported = {m.group(1).split("@")[0] for m in
                    re.finditer(r"\s(?:FUNC|OBJECT)\s+(?:GLOBAL|WEAK)\s+DEFAULT\s+\d+\s+(\S+)", symbols)}
        prefix = "fmi2" if standard == "2.0" else "fmi3"
        assert exported and all(s.startswith(prefix) for s in exported), sorted(exported)[:20]
        if expected is not None:
            assert exported == expected, exported ^ expected
        else:
            assert len(exported) == 75, len(exported)
        needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", readelf("-d", str(lib))))
        assert needed and needed <= ARM_NEEDED, sorted(needed)
        versions = {tuple(int(x) for x in v.split(".")) for v in
                    re.findall(r"Name: GLIBC_(\d+\.\d+(?:\.\d+)?)", readelf("-V", str(lib)))}
        assert versions and max(versions) <= GLIBC_BASELINE, sorted(versions)
    report(f"aarch64-linux FMI {standard}: AArch64 ELF, exports only {prefix}*, needs {sorted(needed)}, "
           f"newest GLIBC {'.'.join(map(str, max(versions)))}")


@pytest.fixture(scope="module")
def masters(tmp_path_factory) -> dict[str, list[str]]:
    """fmu_script for x86_64 (gcc, run natively) and for aarch64 (the cross compiler, run under
    qemu-aarch64 with the cross sysroot's dynamic loader)."""
    for tool, package in ((ARM_CC, "gcc-aarch64-linux-gnu libc6-dev-arm64-cross"), ("qemu-aarch64", "qemu-user")):
        if not shutil.which(tool):
            unavailable(f"{tool} not found (apt-get install {package})")
    if not Path(ARM_SYSROOT, "lib", "ld-linux-aarch64.so.1").exists():
        unavailable(f"{ARM_SYSROOT}/lib/ld-linux-aarch64.so.1 missing (apt-get install libc6-dev-arm64-cross)")
    d = tmp_path_factory.mktemp("fmu_script_arm")
    src = TESTS_DIR / "c" / "fmu_script.c"
    subprocess.run(["gcc", "-O2", "-Wall", "-Werror", "-o", str(d / "x86_64"), str(src), "-ldl"], check=True)
    subprocess.run([ARM_CC, "-O2", "-Wall", "-Werror", "-o", str(d / "aarch64"), str(src), "-ldl"], check=True)
    assert re.search(r"Machine:\s+AArch64", readelf("-h", str(d / "aarch64"))), "the cross-built master is not ARM"
    return {"x86_64": [str(d / "x86_64")], "aarch64": ["qemu-aarch64", "-L", ARM_SYSROOT, str(d / "aarch64")]}


def libraries(standard: str, name: str, tmp_path: Path) -> dict[str, Path]:
    folder = "linux64" if standard == "2.0" else "x86_64-linux"
    return {"x86_64": binary(standard, name, folder, "so", tmp_path),
            "aarch64": binary(standard, name, "aarch64-linux", "so", tmp_path)}


def for_standard(script: list[str], standard: str, info, name: str) -> list[str]:
    """An FMI 2.0 script for FMI 3.0: the same value references (test_fmi3 checks that they are),
    the FMI 3.0 FMU's instantiationToken for the GUID."""
    if standard == "2.0":
        return script
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(fmu_file(standard, name)) as z:
        token = ET.fromstring(z.read("modelDescription.xml")).get("instantiationToken")
    return [line.replace(info.guid, token) for line in script]


def run(masters, cpu: str, standard: str, library: Path, script: list[str], cwd: Path) -> list[str]:
    abi = [] if standard == "2.0" else ["--fmi3"]
    proc = subprocess.run(masters[cpu] + abi + [str(library)], input="\n".join(script) + "\n", capture_output=True,
                          text=True, cwd=cwd, timeout=900)
    assert proc.returncode == 0, f"{cpu} fmu_script exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    assert lines and lines[-1].startswith("errors "), proc.stdout[-2000:]
    return lines


@pytest.mark.parametrize("standard", STANDARDS)
def test_lifecycle_of_every_fmu_under_qemu_matches_x86_64(standard, all_infos, masters, tmp_path):
    worst = {}
    for name, info in all_infos.items():
        script = for_standard(lifecycle_script(info, "state.bin"), standard, info, name)
        libs = libraries(standard, name, tmp_path)
        runs = {}
        for cpu in ("x86_64", "aarch64"):
            d = tmp_path / name / cpu
            d.mkdir(parents=True)
            runs[cpu] = run(masters, cpu, standard, libs[cpu], script, d)
        worst[name] = compare(runs["x86_64"], runs["aarch64"], f"{name} FMI {standard}")
        for transcript in runs.values():
            st = dict((ln.split()[0], ln.split()[1]) for ln in transcript)
            assert st["instantiate_null_guid"] == "null" and st["step_null"] == "3", transcript[:3]
            assert st["load"] == "0" and st["load_corrupted"] == "3" and st["get_bad_vr"] == "3"
            assert st["reset"] == "0" and st["free"] == "0"
            rows = values(transcript)
            assert np.array_equal(rows[51:101], rows[101:151]), f"{name}: the restored FMU state did not replay"
            assert np.all(np.isfinite(rows)), name
            assert int(transcript[-1].split()[1]) >= 4, "the refused calls were not logged as errors"
        steps = [ln for ln in runs["aarch64"] if ln.startswith("step ")]
        assert steps.count("step 0") == 151 and "step 3" in steps, steps[-5:]
    report(f"aarch64 under qemu vs x86_64, FMI {standard}, lifecycle of 151 steps, every Real output: max |diff| = "
           + ", ".join(f"{n} {w:.1e}" for n, w in worst.items()))
    assert max(worst.values()) <= TOL


@pytest.mark.parametrize("standard", STANDARDS)
def test_paper_chirp_through_the_closed_loop_under_qemu_matches_x86_64(standard, closed_loop, masters, tmp_path):
    name = closed_loop.name
    script = for_standard(chirp_script(closed_loop, 0.0, PAPER_STOP), standard, closed_loop, name)
    libs = libraries(standard, name, tmp_path)
    x86 = run(masters, "x86_64", standard, libs["x86_64"], script, tmp_path)
    arm = run(masters, "aarch64", standard, libs["aarch64"], script, tmp_path)
    check_chirp_runs_agree(x86, arm, f"aarch64 under qemu vs x86_64, FMI {standard}", "aarch64", "qemu")


@pytest.mark.parametrize("standard", STANDARDS)
@pytest.mark.parametrize("first,second", [("x86_64", "aarch64"), ("aarch64", "x86_64")])
def test_fmu_state_taken_on_one_cpu_resumes_on_the_other(standard, first, second, closed_loop, masters, tmp_path):
    name = closed_loop.name
    libs = libraries(standard, name, tmp_path)

    def script(*args, **kw):
        return for_standard(chirp_script(closed_loop, *args, **kw), standard, closed_loop, name)

    whole = run(masters, second, standard, libs[second], script(0.0, PAPER_STOP), tmp_path)
    run(masters, first, standard, libs[first], script(0.0, 5.0 + H, save_at=5.0, save="half.bin"), tmp_path)
    resumed = run(masters, second, standard, libs[second], script(5.0, PAPER_STOP, load="half.bin"), tmp_path)
    assert any(ln == "load 0" for ln in resumed), resumed[:12]
    tail = values(whole)[round(5.0 / H):]
    worst = float(np.max(np.abs(values(resumed) - tail)))
    report(f"FMI {standard} FMU state serialized on {first} at t = 5 s, restored on {second}, run to 10 s: "
           f"max |diff| vs a whole run on {second} = {worst:.1e}")
    assert worst <= TOL


# --------------------------------------------------------------------------- macOS, statically

# The oldest macOS each CPU's library must load on (build-fmu/src/platform.rs): Rust's own
# minimum for x86_64 (10.12 Sierra) and the first macOS on Apple silicon (11 Big Sur). Every
# current release is newer.
MACOS_MINIMUM = {"x86_64": (10, 12), "arm64": (11, 0)}
CPU_OF_TUPLE = {"x86_64-darwin": "x86_64", "aarch64-darwin": "arm64"}
# Code signing (Apple's <kern/cs_blobs.h>): the embedded signature SuperBlob, its CodeDirectory,
# the ad-hoc flag (no certificate: what macOS requires of arm64 code at the least).
CSMAGIC_EMBEDDED_SIGNATURE, CSMAGIC_CODEDIRECTORY, CS_ADHOC = 0xFADE0CC0, 0xFADE0C02, 0x2
HASHES = {1: "sha1", 2: "sha256"}


def llvm_tool(name: str) -> str:
    """`name`, or the newest versioned `name-N` (Debian's llvm packages install both)."""
    found = shutil.which(name)
    if found:
        return found
    versioned = sorted(Path("/usr/bin").glob(f"{name}-[0-9]*"), key=lambda p: int(p.name.rsplit("-", 1)[1]))
    if not versioned:
        unavailable(f"{name} not found (apt-get install llvm)")
    return str(versioned[-1])


def slices(library: Path, tmp_path: Path) -> dict[str, Path]:
    """The thin Mach-O file of each CPU of `library` (llvm-lipo)."""
    lipo = llvm_tool("llvm-lipo")
    archs = subprocess.run([lipo, "-archs", str(library)], capture_output=True, text=True, check=True).stdout.split()
    if len(archs) == 1:
        return {archs[0]: library}
    out = {}
    for arch in archs:
        out[arch] = tmp_path / f"{library.stem}-{arch}.dylib"
        subprocess.run([lipo, str(library), "-thin", arch, "-output", str(out[arch])], check=True)
    return out


def load_commands(thin: Path) -> str:
    return subprocess.run([llvm_tool("llvm-objdump"), "--macho", "--private-headers", str(thin)],
                          capture_output=True, text=True, check=True).stdout


def command_fields(dump: str, cmd: str) -> list[dict[str, str]]:
    """The `key value` lines of every load command `cmd` in llvm-objdump's listing."""
    blocks = re.split(r"\nLoad command \d+\n", dump)[1:]
    out = []
    for block in blocks:
        lines = [ln.split(None, 1) for ln in block.strip().splitlines() if ln.strip()]
        fields = {kv[0]: kv[1].strip() if len(kv) > 1 else "" for kv in lines}
        if fields.get("cmd") == cmd:
            out.append(fields)
    return out


def check_ad_hoc_signature(thin: Path, dump: str) -> str:
    """The arm64 slice's embedded signature is ad hoc and its page hashes match the file."""
    sig = command_fields(dump, "LC_CODE_SIGNATURE")
    assert sig, f"{thin.name}: no LC_CODE_SIGNATURE: macOS kills unsigned arm64 code"
    data = thin.read_bytes()
    off, size = int(sig[0]["dataoff"]), int(sig[0]["datasize"])
    blob = data[off:off + size]
    be = lambda at: int.from_bytes(blob[at:at + 4], "big")  # noqa: E731
    assert be(0) == CSMAGIC_EMBEDDED_SIGNATURE, f"{thin.name}: no embedded signature at {off}"
    directories = [be(12 + 8 * i + 4) for i in range(be(8)) if be(12 + 8 * i) == 0]  # slot 0: CodeDirectory
    assert directories, f"{thin.name}: the signature has no CodeDirectory"
    cd = directories[0]
    assert be(cd) == CSMAGIC_CODEDIRECTORY
    flags, hash_offset, n_code = be(cd + 12), be(cd + 16), be(cd + 28)
    code_limit, hash_size, hash_type, page_log2 = be(cd + 32), blob[cd + 36], blob[cd + 37], blob[cd + 39]
    assert flags & CS_ADHOC, f"{thin.name}: the signature is not ad hoc (flags {flags:#x})"
    assert code_limit == off, f"{thin.name}: the signature covers {code_limit} bytes, the code ends at {off}"
    import hashlib
    page = 1 << page_log2
    for i in range(n_code):
        digest = hashlib.new(HASHES[hash_type], data[i * page:min((i + 1) * page, code_limit)]).digest()[:hash_size]
        stored = blob[cd + hash_offset + i * hash_size:cd + hash_offset + (i + 1) * hash_size]
        assert digest == stored, f"{thin.name}: page {i} does not match its code signature hash"
    return f"ad-hoc signature, {n_code} page hashes ({HASHES[hash_type]}) match"


def darwin_libraries(standard: str, name: str, tmp_path: Path) -> dict[str, Path]:
    """The macOS libraries of one FMU: FMI 3.0's two tuples, or FMI 2.0's universal darwin64."""
    if standard == "2.0":
        return {"darwin64": binary(standard, name, "darwin64", "dylib", tmp_path)}
    return {t: binary(standard, name, t, "dylib", tmp_path) for t in CPU_OF_TUPLE}


@pytest.mark.parametrize("standard", STANDARDS)
def test_macos_libraries_pass_every_check_short_of_running(standard, tmp_path):
    """Mach-O dylib of the right CPU (FMI 2.0's darwin64: both slices of one universal file),
    exactly the fmi2* / fmi3* functions exported with Mach-O's leading underscore (nothing else,
    not the linker's ___dso_handle or __mh_dylib_header either), only /usr/lib dependencies, an
    install name without a build path, the minimum macOS of MACOS_MINIMUM, and on arm64 a valid
    ad-hoc code signature."""
    prefix = "_fmi2" if standard == "2.0" else "_fmi3"
    count = 44 if standard == "2.0" else 75
    seen = {}
    for name in FMU_NAMES:
        for folder, library in darwin_libraries(standard, name, tmp_path).items():
            parts = slices(library, tmp_path)
            want_cpus = ["x86_64", "arm64"] if folder == "darwin64" else [CPU_OF_TUPLE[folder]]
            assert sorted(parts) == sorted(want_cpus), f"{library.name}: CPUs {sorted(parts)}, want {want_cpus}"
            for cpu, thin in parts.items():
                dump = load_commands(thin)
                header = dump.split("Load command", 1)[0]
                assert "DYLIB" in header and ("X86_64" if cpu == "x86_64" else "ARM64") in header, header
                symbols = subprocess.run([llvm_tool("llvm-nm"), "--extern-only", "--defined-only", "--just-symbol-name",
                                          str(thin)], capture_output=True, text=True, check=True).stdout.split()
                extra = sorted(set(s for s in symbols if not s.startswith(prefix)))
                assert not extra, f"{folder} {cpu}: exports beyond {prefix}*: {extra[:20]}"
                symbols = [s for s in symbols if s.startswith(prefix)]
                assert len(set(symbols)) == count, f"{folder} {cpu}: {len(set(symbols))} exports, want {count}"
                if standard == "2.0":
                    assert {s[1:] for s in symbols} == FMI2_FUNCTIONS
                (ident,) = [f["name"].split(" (offset")[0] for f in command_fields(dump, "LC_ID_DYLIB")]
                assert ident.startswith("@rpath/") and "/target/" not in ident, f"install name {ident}"
                deps = [f["name"].split(" (offset")[0] for f in command_fields(dump, "LC_LOAD_DYLIB")]
                assert deps and all(d.startswith("/usr/lib/") for d in deps), f"{folder} {cpu}: depends on {deps}"
                assert "/usr/lib/libSystem.B.dylib" in deps, deps
                build = command_fields(dump, "LC_BUILD_VERSION") or command_fields(dump, "LC_VERSION_MIN_MACOSX")
                assert build, f"{folder} {cpu}: no minimum macOS version"
                minos = build[0].get("minos") or build[0].get("version")
                assert tuple(int(x) for x in minos.split(".")[:2]) <= MACOS_MINIMUM[cpu], \
                    f"{folder} {cpu}: needs macOS {minos}, want {MACOS_MINIMUM[cpu]} or older"
                signature = check_ad_hoc_signature(thin, dump) if cpu == "arm64" else "no signature needed"
                seen[f"{folder} {cpu}"] = f"macOS {minos}+, {len(deps)} /usr/lib deps, {signature}"
    report(f"macOS FMI {standard}: " + "; ".join(f"{k}: {v}" for k, v in seen.items()))
