//! The toolchain that builds each platform's library, and the cargo command for it.
//!
//! Two things are looked up per platform of [`crate::platform::PLATFORMS`]:
//! - **Rust**: the compiler that runs build-fmu when its sysroot has the target's standard
//!   library (rustup's `rustup target add`), else Debian's own Rust (`apt-get install rustc-web
//!   cargo-web rust-web-src`): `/usr/bin/cargo` with `/usr/bin/rustc` pinned, which rebuilds the
//!   standard library from its source (`-Zbuild-std`, enabled by `RUSTC_BOOTSTRAP=1` on this
//!   stable compiler). No rustup download is needed, so this works on a machine that reaches
//!   only the package registries.
//! - **the linker** of the platform's [`Linker`]: zig through cargo-zigbuild (Linux against an
//!   old glibc), LLD's Mach-O linker (macOS, against [`LIBSYSTEM_STUB`]), or a C compiler on
//!   PATH.
//!
//! Both standards' libraries of one target build into one target directory, so the target's
//! standard library and dependencies are built once.

use std::env;
use std::ffi::OsString;

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::platform::{Linker, Platform};
use crate::standard::Standard;

/// The glibc the Linux libraries link against when zig is found: manylinux_2_28, i.e. RHEL 8,
/// Debian 10, Ubuntu 20.04 and newer.
pub const GLIBC_BASELINE: &str = "2.28";
/// The install name of the macOS libraries (`LC_ID_DYLIB`): no build path. Importers load the
/// library by its path in the unzipped FMU, so the name only has to be neutral.
const INSTALL_NAME: &str = "@rpath/gimbal_fmu.dylib";
/// Debian's Rust toolchain (packages rustc-web, cargo-web, rust-web-src).
const DEBIAN_RUSTC: &str = "/usr/bin/rustc";
const DEBIAN_CARGO: &str = "/usr/bin/cargo";
/// The source of Debian's standard library (package rust-web-src).
const DEBIAN_RUST_SOURCE: &str = "/usr/lib/rustlib/src/rust";
const DEBIAN_RUST: &str = "apt-get install rustc-web cargo-web rust-web-src";
const ZIG_MISSING: &str =
    "zig is not found (`pip install ziglang`, or CARGO_ZIGBUILD_ZIG_PATH=/path/to/zig)";
const LLD_MISSING: &str = "no LLD that links Mach-O is found (rust-lld beside the rustc that runs \
     build-fmu, /usr/bin/rust-lld of Debian's Rust with `apt-get install lld-22`, or ld64.lld on \
     PATH)";
/// The text stub (Apple's TAPI `.tbd`, version 4) of macOS's `/usr/lib/libSystem.B.dylib`
/// that the macOS libraries link against in place of an Apple SDK: the functions they import
/// (`llvm-nm -u` of both standards' libraries), for both CPUs. zig's bundled stub cannot be used: it names its arm64 slices `arm64e` and
/// `arm64e.x1`, which LLD does not read. A function missing here fails the link with LLD's
/// "undefined symbol" and belongs in this file.
const LIBSYSTEM_STUB: &str = include_str!("libSystem.tbd");
/// The stub of `/usr/lib/libiconv.2.dylib`, which the `libc` crate links (`-liconv`) and the
/// libraries use nothing of (the link drops it: `-dead_strip_dylibs`).
const LIBICONV_STUB: &str = "--- !tapi-tbd
tbd-version: 4
targets: [ x86_64-macos, arm64-macos ]
install-name: '/usr/lib/libiconv.2.dylib'
current-version: 7
compatibility-version: 7
...
";

/// What is on this machine, looked up once for all platforms.
#[derive(Clone, Debug, PartialEq)]
pub struct Tools {
    /// The compiler of the cargo that runs build-fmu (`$RUSTC` or `rustc`) and its sysroot.
    rustc: OsString,
    sysroot: Option<PathBuf>,
    /// Debian's Rust version, or why it cannot be used.
    debian: Result<String, String>,
    /// cargo-zigbuild and zig, or why they cannot be used.
    zig: Result<Zig, String>,
    /// An LLD that links Mach-O, or why none is found.
    lld: Result<Lld, String>,
}

#[derive(Clone, Debug, PartialEq)]
struct Lld {
    path: PathBuf,
    version: String,
}

#[derive(Clone, Debug, PartialEq)]
struct Zig {
    zigbuild: PathBuf,
    version: String,
}

impl Tools {
    pub fn find() -> Tools {
        let rustc = env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
        let sysroot = sysroot(&rustc);
        Tools {
            lld: find_lld(sysroot.as_deref()),
            sysroot,
            rustc,
            debian: debian_rust(),
            zig: find_zig(),
        }
    }
}

/// Where the standard library of a build comes from.
#[derive(Clone, Debug, PartialEq)]
enum Rust {
    /// Installed in the sysroot of this compiler.
    Installed { rustc: OsString },
    /// Debian's, rebuilt from its source with `-Zbuild-std`.
    Debian { version: String },
}

/// How the library is linked.
#[derive(Clone, Debug, PartialEq)]
enum Link {
    /// cargo-zigbuild, against `glibc`.
    Zig {
        zigbuild: PathBuf,
        version: String,
        glibc: String,
    },
    /// This C compiler, as cargo's linker for the target.
    CCompiler(&'static str),
    /// LLD's Mach-O linker, against [`LIBSYSTEM_STUB`].
    Lld(Lld),
    /// cargo's default linker for the machine's own platform.
    Native,
}

/// How one platform's libraries are built.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub platform: &'static Platform,
    rust: Rust,
    link: Link,
}

/// The plan for `platform`, or why it cannot be built here. `glibc`: the user's `--glibc`,
/// which makes a missing zig an error.
pub fn plan(
    platform: &'static Platform,
    tools: &Tools,
    glibc: Option<&str>,
    is_host: bool,
) -> Result<Plan, String> {
    let rust = if tools
        .sysroot
        .as_deref()
        .is_some_and(|s| has_target(s, platform.rust_target))
    {
        Rust::Installed {
            rustc: tools.rustc.clone(),
        }
    } else {
        match &tools.debian {
            Ok(version) => Rust::Debian {
                version: version.clone(),
            },
            Err(why) => {
                return Err(format!(
                    "{} has no standard library for {} (`rustup target add {}` needs rustup's \
                     servers), and {why}",
                    tools.rustc.to_string_lossy(),
                    platform.rust_target,
                    platform.rust_target
                ))
            }
        }
    };
    let zig = |glibc: String| {
        tools.zig.as_ref().map(|z| Link::Zig {
            zigbuild: z.zigbuild.clone(),
            version: z.version.clone(),
            glibc,
        })
    };
    let link = match (&platform.linker, glibc) {
        (Linker::Glibc { .. }, Some(v)) => {
            zig(v.to_owned()).map_err(|why| format!("--glibc {v} needs zig: {why}"))?
        }
        (Linker::Glibc { c_compiler }, None) => match zig(GLIBC_BASELINE.to_owned()) {
            Ok(link) => link,
            Err(_) if is_host => Link::Native,
            Err(why) if on_path(c_compiler).is_some() => {
                eprintln!(
                    "build-fmu: {}: no zig ({why}): linking with {c_compiler}, against its \
                     sysroot's glibc",
                    platform.tuple
                );
                Link::CCompiler(c_compiler)
            }
            Err(why) => {
                return Err(format!(
                    "neither zig ({why}) nor the C compiler {c_compiler} is found \
                     (Debian: apt-get install {})",
                    debian_package(c_compiler)
                ))
            }
        },
        (_, Some(_)) if platform.os() != "linux" => {
            return Err("--glibc applies to the Linux libraries only".into())
        }
        (Linker::Mingw { .. }, _) if is_host => Link::Native,
        (Linker::Mingw { c_compiler }, _) => {
            if on_path(c_compiler).is_none() {
                return Err(format!(
                    "the linker {c_compiler} is not on PATH (Debian: apt-get install {})",
                    debian_package(c_compiler)
                ));
            }
            Link::CCompiler(c_compiler)
        }
        (Linker::MachO { .. }, _) => match &tools.lld {
            Ok(lld) => Link::Lld(lld.clone()),
            Err(_) if is_host => Link::Native,
            Err(why) => return Err(format!("the Mach-O link needs LLD: {why}")),
        },
    };
    Ok(Plan {
        platform,
        rust,
        link,
    })
}

impl Plan {
    /// One line for the user: which toolchain builds the platform.
    pub fn describe(&self) -> String {
        let rust = match &self.rust {
            Rust::Installed { rustc } => format!("{}", rustc.to_string_lossy()),
            Rust::Debian { version } => {
                format!("Debian's {version} ({DEBIAN_CARGO}, std rebuilt with -Zbuild-std)")
            }
        };
        let mut link = match &self.link {
            Link::Zig { version, glibc, .. } => {
                format!("zig {version} (cargo-zigbuild) against glibc {glibc}")
            }
            Link::Lld(Lld { version, .. }) => {
                format!("{version} (ld64.lld) against build-fmu's libSystem stub")
            }
            Link::CCompiler(cc) => (*cc).to_owned(),
            Link::Native => "cargo's default linker".to_owned(),
        };
        if let Linker::MachO { minimum } = self.platform.linker {
            link.push_str(&format!(", macOS {minimum} and newer"));
        }
        format!("{rust}, linked by {link}")
    }

    /// The cargo command that builds `standard`'s library for the platform into `target_dir`,
    /// with the user's `features`, linking `object` (an object file, see [`crate::auditable`])
    /// and keeping the symbols `keep` names.
    ///
    /// Reproducible: every path of the build machine that rustc would write into the library
    /// (panic locations name the source files) is remapped ([`remapped_prefixes`]), and
    /// RUSTFLAGS from the environment, which would replace these flags, are not passed on.
    pub fn command(&self, build: &Build, standard: Standard) -> Command {
        let (cargo, _) = self.rust_tools();
        let mut command = match &self.link {
            Link::Zig { zigbuild, .. } => {
                let mut c = Command::new(zigbuild);
                // cargo-zigbuild runs $CARGO.
                c.env("CARGO", &cargo);
                c
            }
            _ => Command::new(&cargo),
        };
        let target = match &self.link {
            Link::Zig { glibc, .. } => format!("{}.{glibc}", self.platform.rust_target),
            _ => self.platform.rust_target.to_owned(),
        };
        // `cargo rustc`: the link arguments below go to the library's own link only, so both
        // standards (whose objects differ) share every other unit.
        command
            .arg("rustc")
            .current_dir(build.root)
            .env("CARGO_TARGET_DIR", build.target_dir)
            .env_remove("RUSTC_WRAPPER")
            .env_remove("RUSTC_WORKSPACE_WRAPPER")
            .env_remove("RUSTFLAGS")
            .args(["--release", "--locked", "--target", &target])
            .args(["-p", standard.package(), "--lib"]);
        match &self.rust {
            Rust::Installed { rustc } => {
                command.env("RUSTC", rustc);
            }
            Rust::Debian { .. } => {
                // Pinned: with ~/.cargo/bin first on PATH, a bare `rustc` would be rustup's.
                command
                    .env("RUSTC", DEBIAN_RUSTC)
                    .env("RUSTC_BOOTSTRAP", "1")
                    .env_remove("RUSTDOC")
                    .env_remove("RUSTUP_TOOLCHAIN")
                    .arg("-Zbuild-std=std,panic_unwind");
            }
        }
        let mut rustflags: Vec<String> = remapped_prefixes(build)
            .into_iter()
            .map(|(from, to)| format!("--remap-path-prefix={}={to}", from.display()))
            .collect();
        let triple = self.platform.rust_target.to_uppercase().replace('-', "_");
        match &self.link {
            Link::CCompiler(cc) => {
                let linker_var = format!("CARGO_TARGET_{triple}_LINKER");
                if self.platform.os() != "windows" {
                    command.env(linker_var, cc);
                } else {
                    crate::mingw_link::link_through_build_fmu(
                        &mut command,
                        &linker_var,
                        cc,
                        build.target_dir,
                    );
                    // GNU ld writes the link's time into the PE header, and keeps a COFF
                    // symbol table whose import-library symbols name rustc's temporary
                    // directory (another each build): neither belongs in the same bytes from
                    // the same commit. The exports are the export table's, not symbols.
                    rustflags.extend(
                        ["-Clink-arg=-Wl,--no-insert-timestamp", "-Cstrip=symbols"]
                            .map(str::to_owned),
                    );
                }
            }
            Link::Lld(lld) => {
                // rustc hands LLD the list of the cdylib's exports (-exported_symbols_list), so
                // the library exports the C ABI's functions only. The install name is the same
                // for both standards, so that their builds share one standard library
                // (RUSTFLAGS are part of every unit's fingerprint).
                rustflags.extend(
                    [
                        "-Clinker-flavor=ld64.lld",
                        "-Clink-arg=-install_name",
                        &format!("-Clink-arg={INSTALL_NAME}"),
                        "-Clink-arg=-dead_strip_dylibs",
                    ]
                    .map(str::to_owned),
                );
                command
                    .env(format!("CARGO_TARGET_{triple}_LINKER"), &lld.path)
                    .env("SDKROOT", sdk_root(build.target_dir));
            }
            _ => {}
        }
        // The 0x1f-separated form: paths may hold spaces. With --target, cargo gives these to
        // the target's units only, not to build scripts.
        command.env("CARGO_ENCODED_RUSTFLAGS", rustflags.join("\x1f"));
        if let Linker::MachO { minimum } = self.platform.linker {
            command.env("MACOSX_DEPLOYMENT_TARGET", minimum);
        }
        command.args(build.features).arg("--");
        let mut object = OsString::from("-Clink-arg=");
        object.push(build.object);
        command.arg(object);
        for arg in
            crate::auditable::keep_arguments(self.platform, matches!(self.link, Link::Lld(_)))
        {
            command.arg(format!("-Clink-arg={arg}"));
        }
        command
    }

    /// Writes what [`Plan::command`] needs in `target_dir` besides the sources: for the Mach-O
    /// link, the stub SDK of [`sdk_root`].
    pub fn prepare(&self, target_dir: &Path) -> Result<(), String> {
        if !matches!(self.link, Link::Lld(_)) {
            return Ok(());
        }
        let lib = sdk_root(target_dir).join("usr/lib");
        std::fs::create_dir_all(&lib)
            .map_err(|e| format!("cannot create {}: {e}", lib.display()))?;
        // As in Apple's SDKs, libc and libm are libSystem (rustc's std links -lc -lm -lSystem).
        let stubs = [
            ("libSystem.tbd", LIBSYSTEM_STUB),
            ("libc.tbd", LIBSYSTEM_STUB),
            ("libm.tbd", LIBSYSTEM_STUB),
            ("libiconv.tbd", LIBICONV_STUB),
        ];
        for (name, text) in stubs {
            let path = lib.join(name);
            std::fs::write(&path, text)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        }
        Ok(())
    }

    /// Where [`Plan::command`] leaves `standard`'s library.
    pub fn library(&self, target_dir: &Path, standard: Standard) -> PathBuf {
        target_dir
            .join(self.platform.rust_target)
            .join("release")
            .join(self.platform.library_file(standard.lib_name()))
    }

    /// The notice files of the standard library this plan links, (name in the FMU's
    /// `documentation/licenses/rust/`, file).
    pub fn rust_notices(&self) -> Vec<(String, PathBuf)> {
        match &self.rust {
            Rust::Installed { rustc } => {
                let doc = sysroot(rustc).map(|s| s.join("share/doc/rust"));
                doc.into_iter()
                    .flat_map(|d| [d.join("COPYRIGHT-library.html"), d.join("COPYRIGHT")])
                    .find(|p| p.is_file())
                    .map(|p| {
                        let name = p.file_name().unwrap_or_default().to_string_lossy();
                        (format!("installed/{name}"), p)
                    })
                    .into_iter()
                    .collect()
            }
            Rust::Debian { .. } => vec![(
                "debian/COPYRIGHT".to_owned(),
                Path::new(DEBIAN_RUST_SOURCE).join("COPYRIGHT"),
            )],
        }
    }

    /// The compiler and cargo of this plan's builds.
    fn rust_tools(&self) -> (OsString, OsString) {
        match &self.rust {
            Rust::Debian { .. } => (DEBIAN_CARGO.into(), DEBIAN_RUSTC.into()),
            Rust::Installed { rustc } => (
                env::var_os("CARGO").unwrap_or_else(|| "cargo".into()),
                rustc.clone(),
            ),
        }
    }

    /// The source of the standard library this plan links (`library/Cargo.toml` under it),
    /// `None` when std is prebuilt and its source not installed.
    pub fn std_source(&self) -> Option<PathBuf> {
        let source = match &self.rust {
            Rust::Debian { .. } => PathBuf::from(DEBIAN_RUST_SOURCE),
            Rust::Installed { rustc } => sysroot(rustc)?.join("lib/rustlib/src/rust"),
        };
        source
            .join("library/Cargo.toml")
            .is_file()
            .then_some(source)
    }

    /// `cargo metadata` of the standard library's `source` ([`Plan::std_source`]), resolved for
    /// the target with all features.
    pub fn std_metadata(&self, source: &Path) -> Command {
        let (cargo, rustc) = self.rust_tools();
        let mut command = Command::new(cargo);
        command
            .env("RUSTC", rustc)
            .env("RUSTC_BOOTSTRAP", "1")
            .arg("metadata")
            .args(["--format-version", "1", "--locked", "--all-features"])
            .args(["--filter-platform", self.platform.rust_target])
            .arg("--manifest-path")
            .arg(source.join("library/Cargo.toml"));
        command
    }

    /// `rustc --version` of the compiler whose standard library this plan links, e.g.
    /// `rustc 1.96.0 (ac68faa20 2026-05-25)`.
    pub fn rustc_version(&self) -> Result<String, String> {
        let (_, rustc) = self.rust_tools();
        let out = Command::new(&rustc)
            .arg("--version")
            .output()
            .map_err(|e| format!("cannot run {}: {e}", rustc.to_string_lossy()))?;
        let text = String::from_utf8_lossy(&out.stdout);
        // Debian's adds "(built from a source tarball)": the first three words name it.
        let words: Vec<&str> = text.split_whitespace().collect();
        match words.as_slice() {
            [_, version, rest @ ..] if out.status.success() => {
                let mut named = format!("rustc {version}");
                if rest.len() >= 2 {
                    named += &format!(" {} {}", rest[0], rest[1]);
                }
                Ok(named)
            }
            _ => Err(format!(
                "{} --version printed no version",
                rustc.to_string_lossy()
            )),
        }
    }

    /// What to tell a user whose build of this plan failed.
    pub fn hint(&self) -> String {
        format!(
            " The {} libraries need that toolchain working; `--platforms` without {} skips them.",
            self.platform.tuple, self.platform.tuple
        )
    }
}

/// The Debian package that provides `program`.
fn debian_package(program: &str) -> &'static str {
    match program {
        "x86_64-w64-mingw32-gcc" => "gcc-mingw-w64-x86-64",
        "aarch64-linux-gnu-gcc" => "gcc-aarch64-linux-gnu libc6-dev-arm64-cross",
        _ => "gcc",
    }
}

fn on_path(program: &str) -> Option<PathBuf> {
    let paths = env::var_os("PATH")?;
    env::split_paths(&paths)
        .map(|dir| dir.join(program))
        .find(|p| p.is_file())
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

/// Debian's rustc version, if rustc, cargo and the standard library's source are installed.
fn debian_rust() -> Result<String, String> {
    if !Path::new(DEBIAN_RUSTC).is_file() || !Path::new(DEBIAN_CARGO).is_file() {
        return Err(format!(
            "Debian's Rust is not installed ({DEBIAN_RUSTC}, {DEBIAN_CARGO}: {DEBIAN_RUST})"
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

/// The stub SDK the Mach-O link reads its system libraries from (rustc's `SDKROOT`, LLD's
/// `-syslibroot`): `usr/lib/*.tbd` only, written by [`Plan::prepare`].
fn sdk_root(target_dir: &Path) -> PathBuf {
    target_dir.join("macos-sdk")
}

/// The first LLD that links Mach-O (`-flavor darwin`): rust-lld beside the compiler that runs
/// build-fmu (rustup's), Debian's `/usr/bin/rust-lld` (a link to package lld-22's), or
/// `ld64.lld` on PATH.
fn find_lld(sysroot: Option<&Path>) -> Result<Lld, String> {
    let rustup = sysroot
        .and_then(|s| std::fs::read_dir(s.join("lib/rustlib")).ok())
        .into_iter()
        .flatten()
        .flatten()
        .map(|host| host.path().join("bin/rust-lld"));
    let candidates = rustup
        .chain([PathBuf::from("/usr/bin/rust-lld")])
        .chain(on_path("ld64.lld"));
    for path in candidates.filter(|p| p.is_file()) {
        let Ok(out) = Command::new(&path)
            .args(["-flavor", "darwin", "--version"])
            .output()
        else {
            continue;
        };
        // "LLD 22.1.2 (/checkout/src/llvm-project/llvm 1cb4e38...)" -> "LLD 22.1.2"
        let text = String::from_utf8_lossy(&out.stdout);
        let version: Vec<&str> = text.split_whitespace().take(2).collect();
        if out.status.success() && version.first() == Some(&"LLD") {
            return Ok(Lld {
                path,
                version: version.join(" "),
            });
        }
    }
    Err(LLD_MISSING.into())
}

/// cargo-zigbuild on PATH and the zig it will run: `$CARGO_ZIGBUILD_ZIG_PATH`, `zig` on PATH,
/// or the ziglang wheel (`python3 -m ziglang`), the order cargo-zigbuild looks in.
fn find_zig() -> Result<Zig, String> {
    let zigbuild = on_path("cargo-zigbuild")
        .ok_or("cargo-zigbuild is not on PATH (`cargo install --locked cargo-zigbuild@0.24.1`)")?;
    let mut candidates: Vec<Command> = Vec::new();
    if let Some(path) = env::var_os("CARGO_ZIGBUILD_ZIG_PATH") {
        candidates.push(Command::new(path));
    }
    candidates.push(Command::new("zig"));
    let mut python = Command::new("python3");
    python.args(["-m", "ziglang"]);
    candidates.push(python);
    for mut zig in candidates {
        if let Ok(out) = zig.arg("version").output() {
            if out.status.success() {
                let version = String::from_utf8_lossy(&out.stdout).trim().to_owned();
                return Ok(Zig { zigbuild, version });
            }
        }
    }
    Err(ZIG_MISSING.into())
}

/// Where and how [`Plan::command`] builds.
pub struct Build<'a> {
    /// The workspace.
    pub root: &'a Path,
    pub target_dir: &'a Path,
    /// Cargo's home, whose registry holds the crates' sources ([`cargo_home`]).
    pub cargo_home: &'a Path,
    /// cargo's arguments for the user's `--features`.
    pub features: &'a [String],
    /// The object file to link into the library ([`crate::auditable::object_file`]).
    pub object: &'a Path,
}

/// The prefixes of the paths of the build machine that rustc writes into a library (panic
/// locations, `file!()`), and what each becomes: the workspace `/gimbal-fmu` (cargo names its
/// members' files relative to it already), the target directory (generated sources)
/// `/target`, cargo's home (the registry's and git's sources) `/cargo`, so that
/// `/cargo/registry/src/<index>/<crate>-<version>/` still names each crate. rustc applies the
/// last prefix that matches, so a target directory inside the workspace is remapped as the
/// target directory.
pub fn remapped_prefixes(build: &Build) -> Vec<(PathBuf, &'static str)> {
    vec![
        (build.root.to_path_buf(), "/gimbal-fmu"),
        (build.target_dir.to_path_buf(), "/target"),
        (build.cargo_home.to_path_buf(), "/cargo"),
    ]
}

/// Cargo's home as cargo finds it: `$CARGO_HOME` (relative to the current directory), else
/// `~/.cargo`.
pub fn cargo_home() -> Result<PathBuf, String> {
    if let Some(home) = env::var_os("CARGO_HOME").filter(|h| !h.is_empty()) {
        let home = PathBuf::from(home);
        return Ok(if home.is_absolute() {
            home
        } else {
            env::current_dir().map_err(|e| e.to_string())?.join(home)
        });
    }
    env::var_os("HOME")
        .filter(|h| !h.is_empty())
        .map(|h| PathBuf::from(h).join(".cargo"))
        .ok_or_else(|| "neither CARGO_HOME nor HOME is set: set CARGO_HOME to cargo's home".into())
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

/// `cargo metadata` of the workspace at `root` with its dependencies, resolved for `target`
/// (the crates a library for that target links).
pub fn metadata_with_deps(root: &Path, target: &str) -> Result<serde_json::Value, String> {
    let mut command = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    command.current_dir(root).args([
        "metadata",
        "--format-version",
        "1",
        "--locked",
        "--filter-platform",
        target,
    ]);
    json_of(command)
}

pub fn json_of(mut command: Command) -> Result<serde_json::Value, String> {
    let out = command
        .output()
        .map_err(|e| format!("cannot run 'cargo metadata': {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "'cargo metadata' failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("'cargo metadata' printed no JSON: {e}"))
}

/// The `target_directory` that a `cargo metadata` command prints.
pub fn target_dir_of(metadata: Command) -> Result<PathBuf, String> {
    json_of(metadata)?["target_directory"]
        .as_str()
        .map(PathBuf::from)
        .ok_or_else(|| "'cargo metadata' names no target_directory".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platform::named;

    /// A compiler with the standard library of x86_64 Linux only, Debian's Rust, zig and LLD or
    /// not (both or neither).
    fn tools(zig: bool, debian: bool) -> Tools {
        let sysroot = env::temp_dir().join("gimbal-build-fmu-sysroot");
        std::fs::create_dir_all(sysroot.join("lib/rustlib/x86_64-unknown-linux-gnu/lib")).unwrap();
        Tools {
            rustc: "rustc".into(),
            sysroot: Some(sysroot),
            debian: if debian {
                Ok("Rust 1.96.0".into())
            } else {
                Err(format!("Debian's Rust is not installed ({DEBIAN_RUST})"))
            },
            zig: if zig {
                Ok(Zig {
                    zigbuild: "cargo-zigbuild".into(),
                    version: "0.17.1".into(),
                })
            } else {
                Err(ZIG_MISSING.into())
            },
            lld: if zig {
                Ok(Lld {
                    path: "/l/rust-lld".into(),
                    version: "LLD 22.1.2".into(),
                })
            } else {
                Err(LLD_MISSING.into())
            },
        }
    }

    fn env<'a>(command: &'a Command, key: &str) -> Option<&'a std::ffi::OsStr> {
        command
            .get_envs()
            .find(|(k, _)| *k == key)
            .and_then(|(_, v)| v)
    }

    /// A build in `t` of the workspace `.`, cargo's home `/home/u/.cargo`.
    fn build() -> Build<'static> {
        Build {
            root: Path::new("."),
            target_dir: Path::new("t"),
            cargo_home: Path::new("/home/u/.cargo"),
            features: &[],
            object: Path::new("t/deps.o"),
        }
    }

    fn args(command: &Command) -> Vec<String> {
        command
            .get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn linux_links_against_the_glibc_baseline_whenever_zig_is_found() {
        let arm = named("aarch64-linux")[0];
        let p = plan(arm, &tools(true, true), None, false).unwrap();
        let c = p.command(&build(), Standard::Fmi2);
        let a = args(&c);
        assert_eq!(c.get_program(), "cargo-zigbuild");
        assert_eq!(a[..1], ["rustc"]);
        let dash = a.iter().position(|a| a == "--").unwrap();
        assert_eq!(
            a[dash + 1..],
            [
                "-Clink-arg=t/deps.o",
                "-Clink-arg=-Wl,--undefined=AUDITABLE_VERSION_INFO",
                "-Clink-arg=-Wl,--undefined=GIMBAL_FMI_IDS"
            ]
        );
        assert!(a.contains(&"gimbal-fmi2".to_owned()), "{a:?}");
        let flags = env(&c, "CARGO_ENCODED_RUSTFLAGS")
            .unwrap()
            .to_string_lossy();
        let flags: Vec<&str> = flags.split('\x1f').collect();
        assert_eq!(
            flags,
            [
                "--remap-path-prefix=.=/gimbal-fmu",
                "--remap-path-prefix=t=/target",
                "--remap-path-prefix=/home/u/.cargo=/cargo"
            ]
        );
        assert!(
            a.contains(&"aarch64-unknown-linux-gnu.2.28".to_owned()),
            "{a:?}"
        );
        assert!(
            a.contains(&"-Zbuild-std=std,panic_unwind".to_owned()),
            "{a:?}"
        );
        assert!(
            p.describe().contains("against glibc 2.28"),
            "{}",
            p.describe()
        );
        assert_eq!(
            p.library(Path::new("t"), Standard::Fmi3),
            Path::new("t/aarch64-unknown-linux-gnu/release/libgimbal_fmi3.so")
        );
        // Without zig the host builds natively; an explicit --glibc needs zig.
        let host = named("x86_64-linux")[0];
        let native = plan(host, &tools(false, false), None, true).unwrap();
        assert_eq!(native.link, Link::Native);
        let err = plan(host, &tools(false, false), Some("2.17"), true).unwrap_err();
        assert!(err.contains("--glibc 2.17 needs zig"), "{err}");
    }

    #[test]
    fn a_missing_toolchain_says_what_to_install() {
        let mac = named("aarch64-darwin")[0];
        let err = plan(mac, &tools(false, true), None, false).unwrap_err();
        assert!(
            err.contains("needs LLD") && err.contains("apt-get install lld-22"),
            "{err}"
        );
        let err = plan(mac, &tools(true, false), None, false).unwrap_err();
        assert!(
            err.contains("rustup target add") && err.contains(DEBIAN_RUST),
            "{err}"
        );
        let win = named("win64")[0];
        let err = plan(win, &tools(true, true), Some("2.28"), false).unwrap_err();
        assert!(err.contains("Linux libraries only"), "{err}");
    }

    #[test]
    fn macos_links_with_lld_against_the_stub_sdk() {
        let mac = named("aarch64-darwin")[0];
        let p = plan(mac, &tools(true, true), None, false).unwrap();
        let c = p.command(&build(), Standard::Fmi3);
        assert_eq!(c.get_program(), DEBIAN_CARGO);
        let a = args(&c);
        assert_eq!(
            a[a.len() - 2..],
            ["-Clink-arg=-u", "-Clink-arg=_GIMBAL_FMI_IDS"]
        );
        assert_eq!(env(&c, "MACOSX_DEPLOYMENT_TARGET"), Some("11.0".as_ref()));
        assert_eq!(
            env(&c, "CARGO_TARGET_AARCH64_APPLE_DARWIN_LINKER"),
            Some("/l/rust-lld".as_ref())
        );
        let flags = env(&c, "CARGO_ENCODED_RUSTFLAGS").unwrap();
        let flags = flags.to_string_lossy();
        assert!(flags.contains("-Clinker-flavor=ld64.lld"), "{flags}");
        assert!(flags.contains(INSTALL_NAME), "{flags}");
        assert_eq!(env(&c, "SDKROOT"), Some("t/macos-sdk".as_ref()));
        assert!(p.describe().contains("LLD 22.1.2"), "{}", p.describe());
        assert!(
            p.describe().contains("macOS 11.0 and newer"),
            "{}",
            p.describe()
        );

        // The stub SDK: libSystem for both CPUs LLD reads, under the names std links.
        let dir = env::temp_dir().join(format!("gimbal-stub-sdk-{}", std::process::id()));
        p.prepare(&dir).unwrap();
        let lib = dir.join("macos-sdk/usr/lib");
        for name in ["libSystem.tbd", "libc.tbd", "libm.tbd", "libiconv.tbd"] {
            let text = std::fs::read_to_string(lib.join(name)).unwrap();
            assert!(
                text.starts_with("--- !tapi-tbd\ntbd-version: 4\n"),
                "{name}"
            );
            assert!(
                text.contains("targets: [ x86_64-macos, arm64-macos ]"),
                "{name}"
            );
        }
        let system = std::fs::read_to_string(lib.join("libSystem.tbd")).unwrap();
        assert!(system.contains("'/usr/lib/libSystem.B.dylib'"));
        assert!(!system.contains("arm64e"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_target_dir_is_cargos() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let dir = target_dir(root).unwrap();
        let expected =
            env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
        assert_eq!(dir, expected);
        // A shared target directory, as people who set CARGO_TARGET_DIR have.
        let shared = env::temp_dir().join("gimbal-shared-target");
        let mut metadata = metadata_command(root);
        metadata.env("CARGO_TARGET_DIR", &shared);
        assert_eq!(target_dir_of(metadata), Ok(shared));
    }
}
