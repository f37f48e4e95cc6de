"""tests/provision.sh against stub dpkg-query, apt-get and rustc on PATH: what a machine with nothing
installed, one with everything, one provisioned from stale package lists and one without root get
installed, in which order, and which toolchain versions pass. Needs no FMU, no root, no network."""

from __future__ import annotations

import os
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES_TSV = REPO / "tests" / "system-packages.tsv"

DPKG_QUERY = r"""#!/bin/sh
# dpkg-query -W -f='${Status}' PKG: the status kept in $FAKE/db/PKG
pkg="$3"
if [ -f "$FAKE/db/$pkg" ]; then printf '%s' "$(cat "$FAKE/db/$pkg")"; exit 0; fi
echo "dpkg-query: no packages found matching $pkg" >&2; exit 1
"""

# `apt-get update` makes the lists fresh (rustc-web then installs $FRESH_RUST, before it
# $STALE_RUST); `apt-get install` marks its packages installed and writes Debian's rustc stub.
APT_GET = r"""#!/bin/sh
echo "$*" >> "$FAKE/calls"
[ -f "$FAKE/fail" ] && exit 100
case "$1" in
  update) touch "$FAKE/fresh" ;;
  install)
    shift
    for pkg in "$@"; do
      case "$pkg" in -*) continue ;; esac
      echo "install ok installed" > "$FAKE/db/$pkg"
      if [ "$pkg" = rustc-web ]; then
        if [ -f "$FAKE/fresh" ]; then v="$FRESH_RUST"; else v="$STALE_RUST"; fi
        printf '#!/bin/sh\necho "rustc %s (Debian)"\n' "$v" > "$FAKE/debian-rustc"
        chmod +x "$FAKE/debian-rustc"
      fi
    done ;;
esac
"""

HOST_RUSTC = """#!/bin/sh
echo "rustc $HOST_RUST (rustup)"
"""


def packages() -> list[str]:
    rows = [line for line in PACKAGES_TSV.read_text().splitlines() if line.strip() and not line.startswith("#")]
    return [row.split("\t")[0] for row in rows]


def min_rust() -> str:
    return re.search(r'^rust-version\s*=\s*"([0-9.]+)"', (REPO / "Cargo.toml").read_text(), re.M).group(1)


@dataclass
class Machine:
    fake: Path
    env: dict[str, str]

    def install(self, pkg: str, status: str = "install ok installed") -> None:
        (self.fake / "db" / pkg).write_text(status)

    def debian_rust(self, version: str) -> None:
        rustc = self.fake / "debian-rustc"
        rustc.write_text(f'#!/bin/sh\necho "rustc {version} (Debian)"\n')
        rustc.chmod(0o755)

    def everything(self, rust: str = "1.96.0") -> None:
        for pkg in packages():
            self.install(pkg)
        self.debian_rust(rust)

    def run(self, function: str) -> subprocess.CompletedProcess:
        return subprocess.run(["bash", "-c", f"source tests/provision.sh && {function}"], cwd=REPO,
                              env=self.env, capture_output=True, text=True, timeout=60)

    def calls(self) -> list[str]:
        log = self.fake / "calls"
        return log.read_text().splitlines() if log.exists() else []


@pytest.fixture
def machine(tmp_path) -> Machine:
    """A machine with no package installed, stale package lists, root, and rustup's 1.95."""
    fake = tmp_path / "fake"
    (fake / "bin").mkdir(parents=True)
    (fake / "db").mkdir()
    for name, text in (("dpkg-query", DPKG_QUERY), ("apt-get", APT_GET), ("rustc", HOST_RUSTC)):
        (fake / "bin" / name).write_text(text)
        (fake / "bin" / name).chmod(0o755)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PROVISION_", "DEBIAN_RUSTC"))}
    env.update(PATH=f"{fake / 'bin'}:{os.environ['PATH']}", FAKE=str(fake), PROVISION_ROOT=str(REPO),
               DEBIAN_RUSTC=str(fake / "debian-rustc"), PROVISION_AS_ROOT="1",
               HOST_RUST="1.95.0", STALE_RUST="1.85.0", FRESH_RUST="1.96.0")
    return Machine(fake, env)


def test_a_machine_with_nothing_updates_the_lists_once_then_installs_every_package(machine):
    plan = machine.run("provision_plan")
    assert plan.stdout.splitlines() == ["apt-get update", "apt-get install -y " + " ".join(packages())]
    done = machine.run("provision_system")
    assert done.returncode == 0, done.stderr
    assert machine.calls() == ["update -q", "install -y " + " ".join(packages()) + " -q"]
    assert f"Debian's Rust ({machine.fake / 'debian-rustc'}, for the cross builds): rustc 1.96.0" in done.stdout
    # Provisioned once, the next run has nothing to do.
    assert machine.run("provision_plan").stdout == ""


def test_a_machine_with_everything_calls_no_apt_get(machine):
    machine.everything()
    assert machine.run("provision_plan").stdout == ""
    done = machine.run("provision_system")
    assert done.returncode == 0, done.stderr
    assert machine.calls() == []
    assert "every package of tests/system-packages.tsv is installed" in done.stdout


def test_debian_rust_installed_from_stale_lists_is_upgraded_after_an_update(machine):
    """rustc-web 1.85, as a fresh machine's stale lists install it, is older than rust-version:
    the plan reinstalls Debian's Rust after apt-get update, which brings 1.96."""
    machine.everything(rust="1.85.0")
    assert machine.run("provision_plan").stdout.splitlines() == [
        "apt-get update", "apt-get install -y rustc-web cargo-web rust-web-src"]
    done = machine.run("provision_system")
    assert done.returncode == 0, done.stderr
    assert machine.calls()[0] == "update -q"
    assert "rustc 1.96.0" in done.stdout


def test_a_debian_rust_still_too_old_after_the_update_fails_saying_what_to_run(machine):
    machine.env["FRESH_RUST"] = "1.85.0"
    done = machine.run("provision_system")
    assert done.returncode != 0
    assert f"rustc 1.85.0 but the workspace needs rust-version {min_rust()}" in done.stderr
    assert "apt-get update && apt-get install rustc-web cargo-web rust-web-src" in done.stderr


def test_a_host_rust_older_than_rust_version_fails_saying_what_to_run(machine):
    machine.everything()
    machine.env["HOST_RUST"] = "1.80.0"
    done = machine.run("provision_system")
    assert done.returncode != 0
    assert "the host Rust (rustc on PATH) is rustc 1.80.0" in done.stderr
    assert "rustup update stable" in done.stderr


def test_status_not_files_decides(machine):
    """libclang-cpp14 (shipped by the base image, and matched by the old file pattern) is not
    libclang-dev; a package removed with its configuration left is not installed."""
    machine.everything()
    machine.install("libclang-cpp14")
    (machine.fake / "db" / "libclang-dev").unlink()
    machine.install("wine", "deinstall ok config-files")
    assert machine.run("provision_plan").stdout.splitlines() == [
        "apt-get update", "apt-get install -y libclang-dev wine"]


def test_without_root_nothing_is_run_and_the_commands_are_printed(machine):
    machine.env["PROVISION_AS_ROOT"] = "0"
    done = machine.run("provision_system")
    assert done.returncode != 0
    assert machine.calls() == []
    assert "not root with apt-get; run as root:" in done.stderr
    assert "    apt-get update" in done.stderr


def test_a_failing_apt_get_fails_the_provisioning(machine):
    (machine.fake / "fail").touch()
    done = machine.run("provision_system")
    assert done.returncode != 0
    assert machine.calls() == ["update -q"]
    assert "`apt-get update` failed" in done.stderr


def test_version_comparison_is_numeric():
    for have, need, ok in (("1.96.0", "1.89", True), ("1.89", "1.89", True), ("1.100.0", "1.89", True),
                           ("1.85.0", "1.89", False), ("1.9.0", "1.89", False)):
        r = subprocess.run(["bash", "-c", f"source tests/provision.sh && provision_version_at_least {have} {need}"],
                           cwd=REPO, capture_output=True)
        assert (r.returncode == 0) == ok, (have, need)


def test_readme_lists_what_tests_run_installs():
    """README's table of Debian packages is tests/system-packages.tsv, row for row."""
    readme = (REPO / "README.md").read_text()
    table = readme.split("| Debian package | why |\n|---|---|\n", 1)[1].split("\n\n", 1)[0]
    listed = [re.fullmatch(r"\| `([^`]+)` \| (.*) \|", line).groups() for line in table.splitlines()]
    rows = [tuple(line.split("\t")) for line in PACKAGES_TSV.read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    assert listed == rows, "README.md's table of Debian packages differs from tests/system-packages.tsv"
