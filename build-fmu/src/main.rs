//! `cargo run --release -p build-fmu -- [--out DIR] [--variant NAME] [--target TRIPLE]`
//!
//! Builds the `fmu` cdylib with cargo and writes one FMI 2.0 Co-Simulation FMU per variant:
//! `modelDescription.xml` and `documentation/index.html` come from the `fmu` crate linked
//! into this tool (never from loading the built library), so they always match the binary
//! built from the same source.

use std::env;
use std::ffi::OsString;
use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod ssp;

use gimbal_fmu::variants::VARIANTS;
use gimbal_fmu::VariantEntry;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

const USAGE: &str = "\
Usage: cargo run --release -p build-fmu -- [OPTIONS]

Builds the gimbal FMI library and packages one FMI 2.0 Co-Simulation FMU per variant.

Options:
  --out DIR         where to write <modelIdentifier>.fmu (default: <target dir>/fmu)
  --variant NAME    package only this variant (a modelIdentifier, e.g. GimbalPlant)
  --target TRIPLE   cross-build, e.g. x86_64-pc-windows-gnu (needs `rustup target add` and a linker)
  --glibc VERSION   link against glibc VERSION (e.g. 2.28) so the .so loads on older Linux
                    distributions; builds with cargo-zigbuild (`cargo install --locked
                    cargo-zigbuild`, and zig: `pip install ziglang` or CARGO_ZIGBUILD_ZIG_PATH)
  --help            show this text";

#[derive(Debug, Default, PartialEq)]
struct Args {
    out: Option<PathBuf>,
    variant: Option<String>,
    target: Option<String>,
    glibc: Option<String>,
}

/// `Ok(None)`: `--help`.
fn parse_args(args: impl IntoIterator<Item = OsString>) -> Result<Option<Args>, String> {
    let mut parsed = Args::default();
    let mut args = args.into_iter();
    while let Some(arg) = args.next() {
        let arg = arg.to_string_lossy().into_owned();
        let mut value = |name: &str| {
            args.next()
                .ok_or_else(|| format!("{name} needs a value\n\n{USAGE}"))
        };
        match arg.as_str() {
            "--help" | "-h" => return Ok(None),
            "--out" => parsed.out = Some(PathBuf::from(value("--out")?)),
            "--variant" => {
                parsed.variant = Some(value("--variant")?.to_string_lossy().into_owned())
            }
            "--target" => parsed.target = Some(value("--target")?.to_string_lossy().into_owned()),
            "--glibc" => {
                let v = value("--glibc")?.to_string_lossy().into_owned();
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

/// Where an FMU keeps the library for one platform (FMI 2.0 section 2.3).
#[derive(Debug, PartialEq)]
struct Platform {
    /// `binaries/<dir>/`
    dir: &'static str,
    /// File name prefix and extension of cargo's output, e.g. `lib` + `so`.
    prefix: &'static str,
    ext: &'static str,
}

fn platform(os: &str, arch: &str) -> Result<Platform, String> {
    let bits64 = matches!(arch, "x86_64" | "aarch64");
    let bits32 = matches!(arch, "x86" | "i686" | "i586");
    let (dir, prefix, ext) = match (os, bits64, bits32) {
        ("windows", true, _) => ("win64", "", "dll"),
        ("windows", _, true) => ("win32", "", "dll"),
        ("linux", true, _) if arch == "x86_64" => ("linux64", "lib", "so"),
        ("linux", _, true) => ("linux32", "lib", "so"),
        ("macos" | "darwin", true, _) => ("darwin64", "lib", "dylib"),
        _ => {
            return Err(format!(
                "no FMI 2.0 platform folder for {arch} {os}: FMI 2.0 defines win32/win64, linux32/linux64 (x86) and darwin64"
            ))
        }
    };
    Ok(Platform { dir, prefix, ext })
}

/// The platform of a target triple such as `x86_64-pc-windows-gnu`.
fn platform_of_triple(triple: &str) -> Result<Platform, String> {
    let arch = triple.split('-').next().unwrap_or_default();
    let os = ["windows", "linux", "darwin"]
        .into_iter()
        .find(|os| triple.split('-').any(|part| part == *os))
        .unwrap_or("unknown");
    platform(os, arch).map_err(|e| format!("target '{triple}': {e}"))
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

/// `cargo build` (or, with a glibc baseline, `cargo zigbuild` for `<triple>.<glibc>`) of the
/// fmu cdylib.
/// The MinGW-w64 C compiler that rustc links `*-windows-gnu` targets with.
fn mingw_linker(triple: &str) -> Option<String> {
    triple.ends_with("-windows-gnu").then(|| {
        let arch = triple.split('-').next().unwrap_or("x86_64");
        format!("{arch}-w64-mingw32-gcc")
    })
}

fn on_path(program: &str) -> bool {
    env::var_os("PATH")
        .is_some_and(|paths| env::split_paths(&paths).any(|dir| dir.join(program).is_file()))
}

/// Why a cross build for `triple` cannot work on this machine, if it cannot: the target's
/// standard library must be in rustc's sysroot (only rustup's servers provide it) and, for
/// `*-windows-gnu`, the MinGW-w64 linker must be on PATH.
fn missing_for_target(triple: &str) -> Option<String> {
    let rustc = env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    // Without a working rustc, let cargo report the problem.
    let out = Command::new(&rustc)
        .args(["--print", "sysroot"])
        .output()
        .ok()?;
    let sysroot = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    let rustlib = sysroot.join("lib").join("rustlib");
    let mut problems = Vec::new();
    if !rustlib.join(triple).join("lib").is_dir() {
        let mut installed: Vec<String> = fs::read_dir(&rustlib)
            .map(|dir| {
                dir.filter_map(Result::ok)
                    .filter(|e| e.path().join("lib").is_dir())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        installed.sort();
        problems.push(format!(
            "the Rust standard library for {triple} is not installed (no {}; installed: {}). Install it with \
             `rustup target add {triple}`: rustup downloads it from static.rust-lang.org, not from crates.io, so a \
             machine that reaches only crates.io cannot; copy lib/rustlib/{triple} from a machine that has it \
             into this sysroot instead",
            rustlib.join(triple).display(),
            if installed.is_empty() { "none".to_owned() } else { installed.join(", ") }
        ));
    }
    if let Some(linker) = mingw_linker(triple).filter(|l| !on_path(l)) {
        problems.push(format!(
            "the linker {linker} is not on PATH (Debian: apt-get install gcc-mingw-w64-x86-64)"
        ));
    }
    (!problems.is_empty())
        .then(|| format!("cannot build for {triple}: {}", problems.join("; and ")))
}

fn cargo_build(root: &Path, target: Option<&str>, glibc: Option<&str>) -> Result<(), String> {
    let cargo = env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut command = Command::new(&cargo);
    let subcommand = if glibc.is_some() { "zigbuild" } else { "build" };
    command
        .current_dir(root)
        .args([subcommand, "--release", "-p", "fmu"]);
    let target = match (target, glibc) {
        (t, Some(g)) => Some(format!("{}.{g}", t.unwrap_or(HOST_LINUX_TRIPLE))),
        (t, None) => t.map(str::to_string),
    };
    if let Some(target) = &target {
        command.args(["--target", target]);
    }
    let shown = format!(
        "{} {subcommand} --release -p fmu{}",
        cargo.to_string_lossy(),
        target
            .as_deref()
            .map(|t| format!(" --target {t}"))
            .unwrap_or_default()
    );
    eprintln!("build-fmu: running {shown}");
    let status = command.status().map_err(|e| {
        format!("cannot run '{}': {e}. Install Rust (https://rustup.rs) or point the CARGO variable at cargo", cargo.to_string_lossy())
    })?;
    if status.success() {
        return Ok(());
    }
    let hint = match (&target, glibc) {
        (_, Some(_)) => {
            " --glibc needs cargo-zigbuild (`cargo install --locked cargo-zigbuild`) and zig \
             (`pip install ziglang`, or CARGO_ZIGBUILD_ZIG_PATH=/path/to/zig)."
                .to_string()
        }
        (Some(t), None) => format!(
            " Is the target installed (`rustup target add {t}`) and is a linker for it available?"
        ),
        (None, None) => String::new(),
    };
    Err(format!(
        "'{shown}' failed ({status}); see the compiler output above.{hint}"
    ))
}

/// The triple `--glibc` builds for when no `--target` is given.
const HOST_LINUX_TRIPLE: &str = "x86_64-unknown-linux-gnu";

fn write_fmu(
    path: &Path,
    entry: &VariantEntry,
    platform: &Platform,
    library: &[u8],
) -> io::Result<()> {
    let options = zip_options();
    let id = entry.model_identifier;
    let (xml, html) = ((entry.model_description)(), (entry.documentation_html)());
    let files: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), xml.as_bytes()),
        (
            format!("binaries/{}/{id}.{}", platform.dir, platform.ext),
            library,
        ),
        ("documentation/index.html".into(), html.as_bytes()),
    ];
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
    let platform = match &args.target {
        Some(triple) => platform_of_triple(triple)?,
        None => platform(env::consts::OS, env::consts::ARCH)?,
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("build-fmu lives in the workspace");
    if args.glibc.is_some()
        && !args
            .target
            .as_deref()
            .unwrap_or(HOST_LINUX_TRIPLE)
            .contains("linux-gnu")
    {
        return Err("--glibc applies to *-linux-gnu targets only".into());
    }
    if let Some(problem) = args.target.as_deref().and_then(missing_for_target) {
        return Err(problem);
    }
    cargo_build(root, args.target.as_deref(), args.glibc.as_deref())?;

    let target_dir =
        env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    let release = match (&args.target, &args.glibc) {
        (Some(triple), _) => target_dir.join(triple).join("release"),
        (None, Some(_)) => target_dir.join(HOST_LINUX_TRIPLE).join("release"),
        (None, None) => target_dir.join("release"),
    };
    let library_path = release.join(format!("{}gimbal_fmu.{}", platform.prefix, platform.ext));
    let library = fs::read(&library_path).map_err(|e| {
        format!("cannot read the built library {}: {e}. Did cargo build it somewhere else (CARGO_TARGET_DIR)?", library_path.display())
    })?;

    let out = args.out.unwrap_or_else(|| target_dir.join("fmu"));
    fs::create_dir_all(&out).map_err(|e| {
        format!(
            "cannot create the output folder {}: {e}. Choose another with --out DIR",
            out.display()
        )
    })?;
    for entry in &variants {
        let path = out.join(format!("{}.fmu", entry.model_identifier));
        write_atomically(&path, |partial| {
            write_fmu(partial, entry, &platform, &library)
        })?;
        let size = fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!(
            "{:<18} {}  {size} bytes  {} variables  GUID {}",
            entry.model_identifier,
            path.display(),
            (entry.variable_count)(),
            (entry.guid)()
        );
    }
    // The system needs both FMUs of the loop.
    let find = |id: &str| variants.iter().copied().find(|e| e.model_identifier == id);
    if let (Some(plant), Some(controller)) = (find("GimbalPlant"), find("GimbalController")) {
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
        assert_eq!(args(&["--help"]), Ok(None));
        let parsed = args(&[
            "--out",
            "d",
            "--variant",
            "GimbalPlant",
            "--target",
            "x86_64-pc-windows-gnu",
        ])
        .unwrap()
        .unwrap();
        assert_eq!(parsed.out, Some(PathBuf::from("d")));
        assert_eq!(parsed.variant.as_deref(), Some("GimbalPlant"));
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
        assert_eq!(
            platform_of_triple("x86_64-unknown-linux-gnu").unwrap().dir,
            "linux64"
        );
        let win = platform_of_triple("x86_64-pc-windows-gnu").unwrap();
        assert_eq!((win.dir, win.prefix, win.ext), ("win64", "", "dll"));
        assert_eq!(
            platform_of_triple("x86_64-pc-windows-msvc").unwrap().dir,
            "win64"
        );
        assert_eq!(
            platform_of_triple("aarch64-apple-darwin").unwrap().dir,
            "darwin64"
        );
        assert!(platform_of_triple("aarch64-unknown-linux-gnu").is_err());
        assert!(platform_of_triple("wasm32-unknown-unknown").is_err());
    }

    #[test]
    fn a_missing_cross_target_is_named_with_the_install_command() {
        assert_eq!(
            missing_for_target(&host_triple()),
            None,
            "the host target is always installed"
        );
        let fake = "x86_64-pc-windows-gnu-not-a-target";
        let message = missing_for_target(fake).expect("a fake target cannot be installed");
        assert!(
            message.contains(&format!("rustup target add {fake}")),
            "{message}"
        );
        assert!(message.contains("static.rust-lang.org"), "{message}");
        assert_eq!(
            mingw_linker("x86_64-pc-windows-gnu").as_deref(),
            Some("x86_64-w64-mingw32-gcc")
        );
        assert_eq!(mingw_linker("x86_64-pc-windows-msvc"), None);
    }

    fn host_triple() -> String {
        let out = Command::new("rustc").arg("-vV").output().unwrap();
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .find_map(|l| l.strip_prefix("host: ").map(str::to_owned))
            .unwrap()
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
