//! `cargo run --release -p build-fmu -- [--out DIR] [--variant NAME] [--platforms LIST] [--glibc V]`
//!
//! Builds the `fmu` cdylib with cargo for each platform (this machine's, and win64 whenever a
//! Windows toolchain is found, see [`toolchain`]) and each FMI standard (the library exports
//! either the fmi2* or the fmi3* functions, see [`Standard`]), and writes one FMI 2.0 FMU per
//! variant to `<out>/` and one FMI 3.0 FMU per variant to `<out>/fmi3/`, each carrying all
//! platforms: `modelDescription.xml` and `documentation/index.html` come from the
//! `fmu` crate linked into this tool (never from loading the built library), so they always
//! match the binaries built from the same source.

use std::env;
use std::ffi::OsString;
use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod ssp;
mod toolchain;

use gimbal_fmu::variants::VARIANTS;
use gimbal_fmu::VariantEntry;
use toolchain::{WindowsToolchain, WINDOWS_TRIPLE};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

const USAGE: &str = "\
Usage: cargo run --release -p build-fmu -- [OPTIONS]

Builds the gimbal FMI library and packages one FMI 2.0 FMU per variant (<out>/<id>.fmu) and
one FMI 3.0 FMU per variant (<out>/fmi3/<id>.fmu), with a binary for each platform.

Options:
  --out DIR         where to write <modelIdentifier>.fmu (default: <cargo target dir>/fmu)
  --variant NAME    package only this variant (a modelIdentifier, e.g. GimbalPlant)
  --platforms LIST  comma-separated FMI platforms: this machine's (linux64) and win64.
                    Default `auto`: this machine's, plus win64 whenever a Windows toolchain is
                    found (rustup's x86_64-pc-windows-gnu target, or Debian's Rust:
                    apt-get install rustc-web cargo-web rust-web-src gcc-mingw-w64-x86-64).
                    Naming win64 makes a missing toolchain an error; `--platforms linux64`
                    builds linux64 only.
  --fmi LIST        which standards to package: 2, 3 or 2,3 (default 2,3)
  --features LIST   cargo features of the fmu crate to build with (e.g. panic-probe, a test-only
                    fault injection; see fmu/Cargo.toml)
  --glibc VERSION   link the Linux binary against glibc VERSION (e.g. 2.28) so it loads on older
                    distributions; builds with cargo-zigbuild (`cargo install --locked
                    cargo-zigbuild`, and zig: `pip install ziglang` or CARGO_ZIGBUILD_ZIG_PATH)
  --help            show this text";

/// Which platforms to build.
#[derive(Clone, Debug, Default, PartialEq)]
enum Platforms {
    /// This machine's, plus win64 when a toolchain for it is found.
    #[default]
    Auto,
    /// Exactly these FMI platform folders; a missing toolchain is an error.
    List(Vec<String>),
}

#[derive(Debug, Default, PartialEq)]
struct Args {
    out: Option<PathBuf>,
    variant: Option<String>,
    platforms: Platforms,
    features: Option<String>,
    glibc: Option<String>,
    /// `None`: both.
    standards: Option<Vec<Standard>>,
}

/// The FMI standard of an FMU: which functions its library exports (cargo features `fmi2`, the
/// default, and `fmi3` of the fmu crate), where it is written, how its platform folders and
/// its identifier are named.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Standard {
    Fmi2,
    Fmi3,
}

impl Standard {
    const ALL: [Standard; 2] = [Standard::Fmi2, Standard::Fmi3];

    fn parse_list(list: &str) -> Result<Vec<Standard>, String> {
        let mut standards = Vec::new();
        for item in list.split(',').map(str::trim) {
            let standard = match item {
                "2" | "2.0" => Standard::Fmi2,
                "3" | "3.0" => Standard::Fmi3,
                _ => {
                    return Err(format!(
                        "--fmi: '{item}' is not an FMI version; choose 2, 3 or 2,3"
                    ))
                }
            };
            if !standards.contains(&standard) {
                standards.push(standard);
            }
        }
        Ok(standards)
    }

    fn version(self) -> &'static str {
        match self {
            Standard::Fmi2 => "2.0",
            Standard::Fmi3 => "3.0",
        }
    }

    /// The cargo arguments that select the exported functions, with the user's `--features`.
    fn cargo_features(self, extra: Option<&str>) -> Vec<String> {
        let join = |base: &str| match extra {
            Some(extra) => format!("{base},{extra}"),
            None => base.to_owned(),
        };
        match (self, extra) {
            (Standard::Fmi2, None) => Vec::new(),
            (Standard::Fmi2, Some(extra)) => vec!["--features".into(), extra.into()],
            (Standard::Fmi3, _) => {
                vec![
                    "--no-default-features".into(),
                    "--features".into(),
                    join("fmi3"),
                ]
            }
        }
    }

    /// The target dir of the nested cargo builds. FMI 3.0 gets its own: a cdylib's file name
    /// carries no feature hash, so the two builds in one dir would overwrite each other's
    /// library while cargo takes both as up to date.
    fn target_dir(self, target_dir: &Path) -> PathBuf {
        match self {
            Standard::Fmi2 => target_dir.to_owned(),
            Standard::Fmi3 => target_dir.join("fmi3"),
        }
    }

    fn out_dir(self, out: &Path) -> PathBuf {
        match self {
            Standard::Fmi2 => out.to_owned(),
            Standard::Fmi3 => out.join("fmi3"),
        }
    }

    /// `binaries/<folder>/`: FMI 2.0's platform names or FMI 3.0's platform tuples.
    fn binaries_folder(self, platform: &Platform) -> &'static str {
        match self {
            Standard::Fmi2 => platform.dir,
            Standard::Fmi3 => platform.tuple,
        }
    }

    fn model_description(self, entry: &VariantEntry) -> String {
        match self {
            Standard::Fmi2 => (entry.model_description)(),
            Standard::Fmi3 => (entry.model_description_fmi3)(),
        }
    }

    /// The GUID (FMI 2.0) or instantiationToken (FMI 3.0), as the summary line shows it.
    fn token(self, entry: &VariantEntry) -> String {
        match self {
            Standard::Fmi2 => format!("GUID {}", (entry.guid)()),
            Standard::Fmi3 => format!("instantiationToken {}", (entry.instantiation_token)()),
        }
    }
}

/// `Ok(None)`: `--help`.
fn parse_args(args: impl IntoIterator<Item = OsString>) -> Result<Option<Args>, String> {
    let mut parsed = Args::default();
    let mut args = args.into_iter();
    while let Some(arg) = args.next() {
        let arg = arg.to_string_lossy().into_owned();
        let mut value = |name: &str| {
            args.next()
                .map(|v| v.to_string_lossy().into_owned())
                .ok_or_else(|| format!("{name} needs a value\n\n{USAGE}"))
        };
        match arg.as_str() {
            "--help" | "-h" => return Ok(None),
            "--out" => parsed.out = Some(PathBuf::from(value("--out")?)),
            "--variant" => parsed.variant = Some(value("--variant")?),
            "--platforms" => parsed.platforms = parse_platforms(&value("--platforms")?)?,
            "--features" => parsed.features = Some(value("--features")?),
            "--fmi" => parsed.standards = Some(Standard::parse_list(&value("--fmi")?)?),
            "--target" => {
                return Err(format!(
                "--target is replaced by --platforms (e.g. --platforms linux64,win64)\n\n{USAGE}"
            ))
            }
            "--glibc" => {
                let v = value("--glibc")?;
                let valid = v.split('.').count() == 2
                    && v.split('.')
                        .all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
                if !valid {
                    return Err(format!(
                        "--glibc: '{v}' is not a glibc version such as 2.28\n\n{USAGE}"
                    ));
                }
                parsed.glibc = Some(v)
            }
            other => return Err(format!("unknown argument '{other}'\n\n{USAGE}")),
        }
    }
    Ok(Some(parsed))
}

fn parse_platforms(list: &str) -> Result<Platforms, String> {
    if list == "auto" {
        return Ok(Platforms::Auto);
    }
    let names: Vec<String> = list.split(',').map(|p| p.trim().to_owned()).collect();
    let known = [host_platform()?.dir, "win64"];
    match names.iter().find(|n| !known.contains(&n.as_str())) {
        Some(bad) => Err(format!(
            "--platforms: '{bad}' is not a platform this machine builds; choose from {} (or auto)",
            known.join(", ")
        )),
        None => Ok(Platforms::List(names)),
    }
}

/// Where an FMU keeps the library for one platform (FMI 2.0 section 2.3).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Platform {
    /// `binaries/<dir>/` (FMI 2.0)
    dir: &'static str,
    /// `binaries/<tuple>/` (FMI 3.0 platform tuple, e.g. `x86_64-linux`)
    tuple: &'static str,
    /// File name prefix and extension of cargo's output, e.g. `lib` + `so`.
    prefix: &'static str,
    ext: &'static str,
}

fn platform(os: &str, arch: &str) -> Result<Platform, String> {
    let bits64 = matches!(arch, "x86_64" | "aarch64");
    let bits32 = matches!(arch, "x86" | "i686" | "i586");
    let (dir, tuple, prefix, ext) = match (os, bits64, bits32) {
        ("windows", true, _) => ("win64", "x86_64-windows", "", "dll"),
        ("windows", _, true) => ("win32", "x86-windows", "", "dll"),
        ("linux", true, _) if arch == "x86_64" => ("linux64", "x86_64-linux", "lib", "so"),
        ("linux", _, true) => ("linux32", "x86-linux", "lib", "so"),
        ("macos" | "darwin", true, _) if arch == "aarch64" => {
            ("darwin64", "aarch64-darwin", "lib", "dylib")
        }
        ("macos" | "darwin", true, _) => ("darwin64", "x86_64-darwin", "lib", "dylib"),
        _ => {
            return Err(format!(
                "no FMI 2.0 platform folder for {arch} {os}: FMI 2.0 defines win32/win64, linux32/linux64 (x86) and darwin64"
            ))
        }
    };
    Ok(Platform {
        dir,
        tuple,
        prefix,
        ext,
    })
}

/// This machine's platform: the one the host build produces.
fn host_platform() -> Result<Platform, String> {
    platform(env::consts::OS, env::consts::ARCH)
}

fn select(name: Option<&str>) -> Result<Vec<&'static VariantEntry>, String> {
    let names: Vec<&str> = VARIANTS.iter().map(|e| e.model_identifier).collect();
    if VARIANTS.is_empty() {
        return Err("no variants are registered (gimbal_fmu::variants::VARIANTS is empty)".into());
    }
    match name {
        None => Ok(VARIANTS.iter().collect()),
        Some(name) => VARIANTS
            .iter()
            .find(|e| e.model_identifier == name)
            .map(|e| vec![e])
            .ok_or_else(|| {
                format!(
                    "unknown variant '{name}'; the variants are: {}",
                    names.join(", ")
                )
            }),
    }
}

/// Runs a cargo build, saying what runs and, when it fails, what may be missing.
fn run_build(mut command: Command, shown: &str, hint: &str) -> Result<(), String> {
    eprintln!("build-fmu: running {shown}");
    let status = command.status().map_err(|e| {
        format!("cannot run '{shown}': {e}. Install Rust (https://rustup.rs) or point the CARGO variable at cargo")
    })?;
    if status.success() {
        return Ok(());
    }
    Err(format!(
        "'{shown}' failed ({status}); see the compiler output above.{hint}"
    ))
}

/// `cargo build` (or, with a glibc baseline, `cargo zigbuild` for `<host triple>.<glibc>`) of
/// the fmu cdylib for this machine; returns the library's path.
fn build_host(
    root: &Path,
    target_dir: &Path,
    glibc: Option<&str>,
    features: &[String],
) -> Result<PathBuf, String> {
    let cargo = env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut command = Command::new(&cargo);
    let subcommand = if glibc.is_some() { "zigbuild" } else { "build" };
    command
        .current_dir(root)
        .env("CARGO_TARGET_DIR", target_dir)
        .args([subcommand, "--release", "-p", "fmu"]);
    let target = glibc.map(|g| format!("{HOST_LINUX_TRIPLE}.{g}"));
    if let Some(target) = &target {
        command.args(["--target", target]);
    }
    command.args(features);
    let shown = format!(
        "{} {}",
        cargo.to_string_lossy(),
        command
            .get_args()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ")
    );
    let hint = if glibc.is_some() {
        " --glibc needs cargo-zigbuild (`cargo install --locked cargo-zigbuild`) and zig \
         (`pip install ziglang`, or CARGO_ZIGBUILD_ZIG_PATH=/path/to/zig)."
    } else {
        ""
    };
    run_build(command, &shown, hint)?;
    let host = host_platform()?;
    let release = match glibc {
        Some(_) => target_dir.join(HOST_LINUX_TRIPLE).join("release"),
        None => target_dir.join("release"),
    };
    Ok(release.join(format!("{}gimbal_fmu.{}", host.prefix, host.ext)))
}

/// The win64 library built with `toolchain`; returns its path.
fn build_windows(
    root: &Path,
    target_dir: &Path,
    toolchain: &WindowsToolchain,
    features: &[String],
) -> Result<PathBuf, String> {
    let mut command = toolchain.command(root, target_dir);
    command.args(features);
    let shown = format!(
        "{} {}",
        command.get_program().to_string_lossy(),
        command
            .get_args()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ")
    );
    run_build(
        command,
        &shown,
        " The win64 binaries need that toolchain working; `--platforms linux64` skips them.",
    )?;
    Ok(target_dir
        .join(WINDOWS_TRIPLE)
        .join("release")
        .join("gimbal_fmu.dll"))
}

/// The triple `--glibc` builds for.
const HOST_LINUX_TRIPLE: &str = "x86_64-unknown-linux-gnu";

fn write_fmu(
    path: &Path,
    entry: &VariantEntry,
    standard: Standard,
    binaries: &[(Platform, Vec<u8>)],
) -> io::Result<()> {
    let options = zip_options();
    let id = entry.model_identifier;
    let (xml, html) = (
        standard.model_description(entry),
        (entry.documentation_html)(),
    );
    let mut files: Vec<(String, &[u8])> = vec![("modelDescription.xml".into(), xml.as_bytes())];
    for (platform, library) in binaries {
        let folder = standard.binaries_folder(platform);
        files.push((format!("binaries/{folder}/{id}.{}", platform.ext), library));
    }
    files.push(("documentation/index.html".into(), html.as_bytes()));
    let mut zip = ZipWriter::new(File::create(path)?);
    for (name, data) in files {
        zip.start_file(name, options)?;
        zip.write_all(data)?;
    }
    zip.finish()?.sync_all()
}

/// Deflated, fixed timestamp and permissions: the same input gives the same archive bytes.
fn zip_options() -> SimpleFileOptions {
    SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644)
}

/// `GimbalSystem.ssp`: SystemStructure.ssd, OspSystemStructure.xml, the two FMUs and their
/// default parameter sets under resources/.
fn write_ssp(path: &Path, components: &[ssp::Component], fmus: &[Vec<u8>]) -> io::Result<()> {
    let mut files: Vec<(String, Vec<u8>)> = vec![
        (
            "SystemStructure.ssd".into(),
            ssp::system_structure(components).into_bytes(),
        ),
        (
            "OspSystemStructure.xml".into(),
            ssp::osp_system_structure(components).into_bytes(),
        ),
    ];
    for (c, fmu) in components.iter().zip(fmus) {
        files.push((c.source(), fmu.clone()));
        files.push((c.parameter_file(), ssp::parameter_values(c).into_bytes()));
    }
    let mut zip = ZipWriter::new(File::create(path)?);
    for (name, data) in files {
        zip.start_file(name, zip_options())?;
        zip.write_all(&data)?;
    }
    zip.finish()?.sync_all()
}

/// Write `final_path` through a temporary file beside it, so a failure leaves nothing broken.
fn write_atomically(
    final_path: &Path,
    write: impl FnOnce(&Path) -> io::Result<()>,
) -> Result<(), String> {
    let name = final_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let partial = final_path.with_file_name(format!(".{name}.partial"));
    let written = write(&partial).and_then(|()| fs::rename(&partial, final_path));
    written.map_err(|e| {
        let _ = fs::remove_file(&partial);
        format!(
            "cannot write {}: {e}. Choose another folder with --out DIR",
            final_path.display()
        )
    })
}

/// Whether and how to build win64: one line on stderr says which toolchain, or why none.
fn windows_plan(
    host: &Platform,
    platforms: &Platforms,
) -> Result<Option<WindowsToolchain>, String> {
    let asked = match platforms {
        Platforms::Auto => false,
        Platforms::List(list) if list.iter().any(|p| p == "win64") => true,
        Platforms::List(_) => {
            eprintln!("build-fmu: win64: not built (--platforms without win64)");
            return Ok(None);
        }
    };
    if host.dir == "win64" {
        return Ok(None); // the host build is the Windows one
    }
    match toolchain::find_windows_toolchain() {
        Ok(toolchain) => {
            eprintln!("build-fmu: win64: building with {}", toolchain.describe());
            Ok(Some(toolchain))
        }
        Err(why) if asked => Err(format!("--platforms asks for win64, but: {why}")),
        Err(why) => {
            eprintln!(
                "build-fmu: win64: not built, no Windows toolchain: {why}. The FMUs carry {} only \
                 (`--platforms {}` says so explicitly)",
                host.dir, host.dir
            );
            Ok(None)
        }
    }
}

fn read_library(path: &Path) -> Result<Vec<u8>, String> {
    fs::read(path).map_err(|e| {
        format!(
            "cannot read the built library {}: {e}. Did cargo build it somewhere else?",
            path.display()
        )
    })
}

/// The library of every platform asked for, built with `features` into `target_dir`.
fn build_libraries(
    root: &Path,
    target_dir: &Path,
    host: &Platform,
    windows: Option<&WindowsToolchain>,
    platforms: &Platforms,
    glibc: Option<&str>,
    features: &[String],
) -> Result<Vec<(Platform, Vec<u8>)>, String> {
    let mut binaries = Vec::new();
    let wants_host = match platforms {
        Platforms::Auto => true,
        Platforms::List(list) => list.iter().any(|p| p == host.dir),
    };
    if wants_host {
        let path = build_host(root, target_dir, glibc, features)?;
        binaries.push((*host, read_library(&path)?));
    }
    if let Some(toolchain) = windows {
        let path = build_windows(root, target_dir, toolchain, features)?;
        let win = platform("windows", "x86_64")?;
        binaries.push((win, read_library(&path)?));
    }
    if binaries.is_empty() {
        return Err(format!(
            "--platforms names no platform this machine builds ({})",
            host.dir
        ));
    }
    Ok(binaries)
}

fn run(args: Args) -> Result<(), String> {
    let variants = select(args.variant.as_deref())?;
    for entry in &variants {
        if let Err(errors) = (entry.validate)() {
            return Err(format!(
                "the variable table of {} is invalid (fix it in fmu/src/variants/):\n  - {}",
                entry.model_identifier,
                errors.join("\n  - ")
            ));
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("build-fmu lives in the workspace");
    let host = host_platform()?;
    if args.glibc.is_some() && host.dir != "linux64" {
        return Err("--glibc applies to the Linux build only".into());
    }
    let windows = windows_plan(&host, &args.platforms)?;
    let target_dir = toolchain::target_dir(root)?;

    let out = args.out.unwrap_or_else(|| target_dir.join("fmu"));
    let standards = args.standards.unwrap_or_else(|| Standard::ALL.to_vec());
    for &standard in &standards {
        let binaries = build_libraries(
            root,
            &standard.target_dir(&target_dir),
            &host,
            windows.as_ref(),
            &args.platforms,
            args.glibc.as_deref(),
            &standard.cargo_features(args.features.as_deref()),
        )?;
        let dir = standard.out_dir(&out);
        fs::create_dir_all(&dir).map_err(|e| {
            format!(
                "cannot create the output folder {}: {e}. Choose another with --out DIR",
                dir.display()
            )
        })?;
        for entry in &variants {
            let path = dir.join(format!("{}.fmu", entry.model_identifier));
            write_atomically(&path, |partial| {
                write_fmu(partial, entry, standard, &binaries)
            })?;
            let size = fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let dirs: Vec<&str> = binaries
                .iter()
                .map(|(p, _)| standard.binaries_folder(p))
                .collect();
            println!(
                "{:<18} FMI {}  {}  {size} bytes  {} variables  {}  {}",
                entry.model_identifier,
                standard.version(),
                path.display(),
                (entry.variable_count)(),
                dirs.join("+"),
                standard.token(entry)
            );
        }
    }
    // The system needs both FMUs of the loop, in FMI 2.0 (the SSP masters tested run FMI 2.0).
    let find = |id: &str| variants.iter().copied().find(|e| e.model_identifier == id);
    let pair = (find("GimbalPlant"), find("GimbalController"));
    if let (true, (Some(plant), Some(controller))) = (standards.contains(&Standard::Fmi2), pair) {
        let components = [
            ssp::Component::new("plant", plant),
            ssp::Component::new("controller", controller),
        ];
        let fmus = components
            .iter()
            .map(|c| {
                let p = out.join(format!("{}.fmu", c.entry.model_identifier));
                fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let path = out.join(format!("{}.ssp", ssp::SYSTEM_NAME));
        write_atomically(&path, |partial| write_ssp(partial, &components, &fmus))?;
        let size = fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!(
            "{:<18} {}  {size} bytes  plant + controller, connected by name",
            ssp::SYSTEM_NAME,
            path.display()
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse_args(env::args_os().skip(1)) {
        Ok(None) => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        Ok(Some(args)) => match run(args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(message) => {
                eprintln!("build-fmu: error: {message}");
                ExitCode::FAILURE
            }
        },
        Err(message) => {
            eprintln!("build-fmu: error: {message}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[&str]) -> Result<Option<Args>, String> {
        parse_args(list.iter().map(OsString::from))
    }

    #[test]
    fn arguments() {
        assert_eq!(args(&[]), Ok(Some(Args::default())));
        let fmi = |list: &str| args(&["--fmi", list]).map(|a| a.unwrap().standards);
        assert_eq!(fmi("3"), Ok(Some(vec![Standard::Fmi3])));
        assert_eq!(
            fmi("2, 3.0,2"),
            Ok(Some(vec![Standard::Fmi2, Standard::Fmi3]))
        );
        assert!(fmi("4").unwrap_err().contains("'4' is not an FMI version"));
        assert_eq!(
            Standard::Fmi3.cargo_features(Some("panic-probe")),
            ["--no-default-features", "--features", "fmi3,panic-probe"]
        );
        assert!(Standard::Fmi2.cargo_features(None).is_empty());
        assert_eq!(args(&["--help"]), Ok(None));
        let parsed = args(&[
            "--out",
            "d",
            "--variant",
            "GimbalPlant",
            "--platforms",
            "linux64,win64",
        ])
        .unwrap()
        .unwrap();
        assert_eq!(parsed.out, Some(PathBuf::from("d")));
        assert_eq!(parsed.variant.as_deref(), Some("GimbalPlant"));
        assert_eq!(
            args(&["--features", "panic-probe"])
                .unwrap()
                .unwrap()
                .features
                .as_deref(),
            Some("panic-probe")
        );
        assert_eq!(
            parsed.platforms,
            Platforms::List(vec!["linux64".into(), "win64".into()])
        );
        assert_eq!(
            args(&["--platforms", "auto"]).unwrap().unwrap().platforms,
            Platforms::Auto
        );
        let bad = args(&["--platforms", "linux64,win32"]).unwrap_err();
        assert!(
            bad.contains("'win32' is not a platform") && bad.contains("win64"),
            "{bad}"
        );
        assert!(args(&["--target", "x86_64-pc-windows-gnu"])
            .unwrap_err()
            .contains("replaced by --platforms"));
        assert!(args(&["--out"])
            .unwrap_err()
            .contains("--out needs a value"));
        assert!(args(&["--frobnicate"])
            .unwrap_err()
            .contains("unknown argument '--frobnicate'"));
        assert_eq!(
            args(&["--glibc", "2.28"])
                .unwrap()
                .unwrap()
                .glibc
                .as_deref(),
            Some("2.28")
        );
        for bad in ["2", "2.28.1", "two.28", "2."] {
            assert!(
                args(&["--glibc", bad])
                    .unwrap_err()
                    .contains("is not a glibc version"),
                "{bad}"
            );
        }
    }

    #[test]
    fn platforms() {
        assert_eq!(platform("linux", "x86_64").unwrap().dir, "linux64");
        assert_eq!(platform("linux", "x86_64").unwrap().tuple, "x86_64-linux");
        assert_eq!(
            platform("windows", "x86_64").unwrap().tuple,
            "x86_64-windows"
        );
        let win = platform("windows", "x86_64").unwrap();
        assert_eq!((win.dir, win.prefix, win.ext), ("win64", "", "dll"));
        assert_eq!(platform("macos", "aarch64").unwrap().dir, "darwin64");
        assert!(platform("linux", "aarch64").is_err());
        assert!(platform("unknown", "wasm32").is_err());
    }

    #[test]
    fn asking_for_linux64_only_builds_no_windows_binary() {
        let host = host_platform().unwrap();
        let only_host = Platforms::List(vec![host.dir.to_owned()]);
        assert_eq!(windows_plan(&host, &only_host), Ok(None));
    }

    #[test]
    fn asking_for_win64_without_a_toolchain_is_an_error_that_says_why() {
        let host = host_platform().unwrap();
        let asked = Platforms::List(vec!["win64".into()]);
        match toolchain::find_windows_toolchain() {
            Ok(found) => assert_eq!(windows_plan(&host, &asked), Ok(Some(found))),
            Err(why) => {
                assert!(
                    why.contains("rustup target add") || why.contains("apt-get install"),
                    "{why}"
                );
                let err = windows_plan(&host, &asked).unwrap_err();
                assert!(err.contains("--platforms asks for win64"), "{err}");
                assert_eq!(windows_plan(&host, &Platforms::Auto), Ok(None));
            }
        }
    }

    #[test]
    fn the_target_dir_is_cargos() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let dir = toolchain::target_dir(root).unwrap();
        let expected =
            env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
        assert_eq!(dir, expected);
        // A shared target directory, as people who set CARGO_TARGET_DIR have.
        let shared = env::temp_dir().join("gimbal-shared-target");
        let mut metadata = toolchain::metadata_command(root);
        metadata.env("CARGO_TARGET_DIR", &shared);
        assert_eq!(toolchain::target_dir_of(metadata), Ok(shared));
    }

    #[test]
    fn unknown_variant_lists_the_valid_names() {
        match select(Some("Nope")) {
            Err(e) if VARIANTS.is_empty() => assert!(e.contains("no variants")),
            Err(e) => assert!(
                e.contains("unknown variant 'Nope'") && e.contains(VARIANTS[0].model_identifier)
            ),
            Ok(_) => panic!("accepted an unknown variant"),
        }
    }
}
