#!/usr/bin/env bash
# System provisioning for tests/run: which Debian packages are missing, the install plan, and the
# Rust toolchains' versions against the workspace's rust-version.
#
#   source tests/provision.sh; provision_system      (what tests/run does)
#   bash tests/provision.sh plan                     (prints the plan, changes nothing)
#
# The plan, in order: nothing at all when every package is installed and new enough; otherwise
# one `apt-get update` (a fresh machine's package lists are stale: they offer rustc-web 1.85),
# then one `apt-get install` of every missing or too-old package. Presence is the package status
# (`dpkg-query -W -f='${Status}'`), never a file pattern. tests/test_provision.py runs these
# functions against stub dpkg-query / apt-get / rustc on PATH.
#
# Environment: PROVISION_ROOT (repo root; default: this file's parent), DEBIAN_RUSTC (Debian's
# rustc, default /usr/bin/rustc), PROVISION_AS_ROOT (1/0, default: whether id -u is 0).

PROVISION_ROOT="${PROVISION_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
DEBIAN_RUSTC="${DEBIAN_RUSTC:-/usr/bin/rustc}"

# The packages of tests/system-packages.tsv, one per line.
provision_packages() {
    grep -v '^#' "$PROVISION_ROOT/tests/system-packages.tsv" | grep -v '^[[:space:]]*$' | cut -f1
}

# The workspace's minimum Rust, from `rust-version` in Cargo.toml.
provision_min_rust() {
    sed -n 's/^rust-version *= *"\([0-9.]*\)".*/\1/p' "$PROVISION_ROOT/Cargo.toml" | head -n1
}

# True when the package's status is "install ok installed".
provision_installed() {
    [ "$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null)" = "install ok installed" ]
}

# The version `rustc --version` prints (1.96.0), for the rustc given.
provision_rustc_version() {
    "$1" --version 2>/dev/null | sed -n 's/^rustc \([0-9][0-9.]*\).*/\1/p'
}

# True when version $1 >= version $2 (dotted numbers).
provision_version_at_least() {
    [ "$(printf '%s\n%s\n' "$2" "$1" | sort -V | head -n1)" = "$2" ]
}

# The packages to install: missing ones, and Debian's Rust when the installed one is older than
# rust-version (reinstalling it after apt-get update upgrades it).
provision_missing() {
    local pkg min have
    min="$(provision_min_rust)"
    for pkg in $(provision_packages); do
        if ! provision_installed "$pkg"; then
            echo "$pkg"
        elif [ "$pkg" = rustc-web ] || [ "$pkg" = cargo-web ] || [ "$pkg" = rust-web-src ]; then
            have="$(provision_rustc_version "$DEBIAN_RUSTC")"
            if [ -z "$have" ] || ! provision_version_at_least "$have" "$min"; then
                echo "$pkg"
            fi
        fi
    done
}

# The plan as apt-get command lines, in order (empty when there is nothing to do).
provision_plan() {
    local missing
    missing="$(provision_missing | tr '\n' ' ' | sed 's/ *$//')"
    [ -n "$missing" ] || return 0
    echo "apt-get update"
    echo "apt-get install -y $missing"
}

# Fails unless the rustc given is at least rust-version, saying what to run.
provision_check_rustc() {
    local rustc="$1" what="$2" fix="$3" min have
    min="$(provision_min_rust)"
    have="$(provision_rustc_version "$rustc")"
    if [ -z "$have" ]; then
        echo "provision: $what ($rustc) does not run; $fix" >&2
        return 1
    fi
    if ! provision_version_at_least "$have" "$min"; then
        echo "provision: $what is rustc $have but the workspace needs rust-version $min (Cargo.toml); $fix" >&2
        return 1
    fi
    echo "$what: rustc $have (>= $min)"
}

# Installs what the plan says, then checks both toolchains. Fails with what to run.
provision_system() {
    local plan as_root line
    plan="$(provision_plan)"
    as_root="${PROVISION_AS_ROOT:-$([ "$(id -u)" = 0 ] && echo 1 || echo 0)}"
    if [ -n "$plan" ]; then
        if [ "$as_root" != 1 ] || ! command -v apt-get >/dev/null; then
            echo "provision: missing Debian packages and not root with apt-get; run as root:" >&2
            echo "$plan" | sed 's/^/    /' >&2
            return 1
        fi
        while IFS= read -r line; do
            echo "provision: $line"
            # shellcheck disable=SC2086
            if ! DEBIAN_FRONTEND=noninteractive $line -q >/dev/null; then
                echo "provision: \`$line\` failed; run it by hand to see why" >&2
                return 1
            fi
        done <<< "$plan"
    else
        echo "provision: every package of tests/system-packages.tsv is installed"
    fi
    provision_check_rustc rustc "the host Rust (rustc on PATH)" \
        "update it (rustup update stable) or put a newer rustc first on PATH" || return 1
    provision_check_rustc "$DEBIAN_RUSTC" "Debian's Rust ($DEBIAN_RUSTC, for the cross builds)" \
        "run apt-get update && apt-get install rustc-web cargo-web rust-web-src (apt-cache policy rustc-web shows the version offered)" \
        || return 1
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
    case "${1:-}" in
        plan) provision_plan ;;
        system) provision_system ;;
        *) echo "usage: bash tests/provision.sh plan|system" >&2; exit 2 ;;
    esac
fi
