//! Which Rust toolchain builds the library for each FMU platform, and the cargo command for it.
//!
//! The host platform is built with the cargo that runs build-fmu (through cargo-zigbuild with
//! `--glibc`). win64 is cross-compiled for `x86_64-pc-windows-gnu` with the first of:
//! 1. rustup's target: the standard library for the triple in the sysroot of `rustc` (or
//!    `$RUSTC`), plus the MinGW-w64 linker;
//! 2. Debian's own Rust (`apt-get install rustc-web cargo-web rust-web-src
//!    gcc-mingw-w64-x86-64`): `/usr/bin/cargo` with `/usr/bin/rustc` pinned, which rebuilds
//!    the standard library from its source (`-Zbuild-std`, enabled by `RUSTC_BOOTSTRAP=1` on this
//!    stable compiler). No rustup download is needed, so it works on a machine that reaches
//!    only the package registries.

use std::env;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The Rust target of the win64 binaries.
pub const WINDOWS_TRIPLE: &str = "x86_64-pc-windows-gnu";
/// The MinGW-w64 C compiler that rustc links `x86_64-pc-windows-gnu` with.
pub const MINGW_LINKER: &str = "x86_64-w64-mingw32-gcc";
/// Debian's Rust toolchain (packages rustc-web, cargo-web, rust-web-src).
const DEBIAN_RUSTC: &str = "/usr/bin/rustc";
const DEBIAN_CARGO: &str = "/usr/bin/cargo";

/// A way to build the win64 library.
#[derive(Clone, Debug, PartialEq)]
pub enum WindowsToolchain {
    /// rustup's installed target, built by the cargo that runs build-fmu.
    Rustup { rustc: OsString },
    /// Debian's rustc and cargo, rebuilding std from its source.
    Debian { version: String },
}

impl WindowsToolchain {
    /// One line for the user: which toolchain builds win64.
    pub fn describe(&self) -> String {
        match self {
            Self::Rustup { rustc } => format!(
                "rustup's {WINDOWS_TRIPLE} target ({} and {MINGW_LINKER})",
                rustc.to_string_lossy()
            ),
            Self::Debian { version } => format!(
                "Debian's {version} ({DEBIAN_CARGO}, std rebuilt with -Zbuild-std) and {MINGW_LINKER}"
            ),
        }
    }

    /// The cargo command that builds the fmu cdylib for win64 into `target_dir`.
    pub fn command(&self, root: &Path, target_dir: &Path) -> Command {
        let mut command = match self {
            Self::Rustup { rustc } => {
                let mut c = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
                c.env("RUSTC", rustc);
                c
            }
            Self::Debian { .. } => {
                let mut c = Command::new(DEBIAN_CARGO);
                // Pinned: with ~/.cargo/bin first on PATH, a bare `rustc` would be rustup's.
                c.env("RUSTC", DEBIAN_RUSTC)
                    .env("RUSTC_BOOTSTRAP", "1")
                    .env_remove("RUSTDOC")
                    .env_remove("RUSTUP_TOOLCHAIN");
                c
            }
        };
        command
            .current_dir(root)
            .env("CARGO_TARGET_DIR", target_dir)
            .env(
                format!(
                    "CARGO_TARGET_{}_LINKER",
                    WINDOWS_TRIPLE.to_uppercase().replace('-', "_")
                ),
                MINGW_LINKER,
            )
            .env_remove("RUSTC_WRAPPER")
            .env_remove("RUSTC_WORKSPACE_WRAPPER")
            .args([
                "build",
                "--release",
                "--locked",
                "-p",
                "fmu",
                "--target",
                WINDOWS_TRIPLE,
            ]);
        if matches!(self, Self::Debian { .. }) {
            command.arg("-Zbuild-std=std,panic_unwind");
        }
        command
    }
}

fn on_path(program: &str) -> bool {
    env::var_os("PATH")
        .is_some_and(|paths| env::split_paths(&paths).any(|dir| dir.join(program).is_file()))
}

fn sysroot(rustc: &OsString) -> Option<PathBuf> {
    let out = Command::new(rustc)
        .args(["--print", "sysroot"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
}

/// The standard library of `triple` is installed in `sysroot` (rustup's layout).
fn has_target(sysroot: &Path, triple: &str) -> bool {
    sysroot
        .join("lib")
        .join("rustlib")
        .join(triple)
        .join("lib")
        .is_dir()
}

/// The first toolchain that can build win64 here, or why there is none.
pub fn find_windows_toolchain() -> Result<WindowsToolchain, String> {
    let mut problems = Vec::new();
    if !on_path(MINGW_LINKER) {
        problems.push(format!(
            "the linker {MINGW_LINKER} is not on PATH (Debian: apt-get install gcc-mingw-w64-x86-64)"
        ));
    }
    let rustc = env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let rustup = sysroot(&rustc).is_some_and(|s| has_target(&s, WINDOWS_TRIPLE));
    let debian = debian_rust();
    if problems.is_empty() {
        if rustup {
            return Ok(WindowsToolchain::Rustup { rustc });
        }
        if let Ok(version) = &debian {
            return Ok(WindowsToolchain::Debian {
                version: version.clone(),
            });
        }
    }
    if !rustup {
        problems.push(format!(
            "{} has no standard library for {WINDOWS_TRIPLE} (`rustup target add {WINDOWS_TRIPLE}` \
             needs rustup's servers)",
            rustc.to_string_lossy()
        ));
    }
    if let Err(why) = debian {
        problems.push(why);
    }
    Err(problems.join("; "))
}

/// Debian's rustc version, if rustc, cargo and the standard library's source are installed.
fn debian_rust() -> Result<String, String> {
    const INSTALL: &str = "apt-get install rustc-web cargo-web rust-web-src";
    if !Path::new(DEBIAN_RUSTC).is_file() || !Path::new(DEBIAN_CARGO).is_file() {
        return Err(format!(
            "Debian's Rust is not installed ({DEBIAN_RUSTC}, {DEBIAN_CARGO}: {INSTALL})"
        ));
    }
    let sysroot = sysroot(&DEBIAN_RUSTC.into())
        .ok_or_else(|| format!("{DEBIAN_RUSTC} --print sysroot failed"))?;
    let source = sysroot.join("lib/rustlib/src/rust/library/Cargo.lock");
    if !source.is_file() {
        return Err(format!(
            "the standard library's source is missing ({}: apt-get install rust-web-src)",
            source.display()
        ));
    }
    let out = Command::new(DEBIAN_RUSTC)
        .arg("--version")
        .output()
        .map_err(|e| format!("cannot run {DEBIAN_RUSTC}: {e}"))?;
    let version = String::from_utf8_lossy(&out.stdout);
    // "rustc 1.96.0 (ac68faa20 2026-05-25) (built from a source tarball)" -> "Rust 1.96.0"
    let number = version.split_whitespace().nth(1).unwrap_or("?");
    Ok(format!("Rust {number}"))
}

/// The target directory cargo uses for the workspace at `root` (`cargo metadata`), so that
/// `CARGO_TARGET_DIR` and `build.target-dir` in a cargo config are honoured.
pub fn target_dir(root: &Path) -> Result<PathBuf, String> {
    target_dir_of(metadata_command(root))
}

/// `cargo metadata` for the workspace at `root`.
pub fn metadata_command(root: &Path) -> Command {
    let mut command = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    command.current_dir(root).args([
        "metadata",
        "--format-version",
        "1",
        "--no-deps",
        "--offline",
    ]);
    command
}

/// The `target_directory` that a `cargo metadata` command prints.
pub fn target_dir_of(mut metadata: Command) -> Result<PathBuf, String> {
    let out = metadata
        .output()
        .map_err(|e| format!("cannot run 'cargo metadata': {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "'cargo metadata' failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let metadata: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("'cargo metadata' printed no JSON: {e}"))?;
    metadata["target_directory"]
        .as_str()
        .map(PathBuf::from)
        .ok_or_else(|| "'cargo metadata' names no target_directory".to_string())
}
