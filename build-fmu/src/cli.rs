//! The command line: `cargo run --release -p build-fmu -- [OPTIONS]`.

use std::ffi::OsString;
use std::path::PathBuf;

use crate::platform::{self, Platform, PLATFORMS};
use crate::standard::Standard;

/// `--help`: the options, and the platforms from the table.
pub fn usage() -> String {
    let mut platforms = String::new();
    for p in PLATFORMS {
        platforms += &format!(
            "\n                    {:<15} FMI 2.0 binaries/{}/; {}",
            p.tuple, p.fmi2_folder, p.checked
        );
    }
    format!(
        "\
Usage: cargo run --release -p build-fmu -- [OPTIONS]
       cargo run --release -p build-fmu -- verify FILE.fmu...

Builds the gimbal FMI library and packages one FMI 2.0 FMU per variant (<out>/<id>.fmu) and
one FMI 3.0 FMU per variant (<out>/fmi3/<id>.fmu), with a binary for each platform, its
bill of materials (documentation/sbom.cdx.json) and its licenses.

`verify` checks FMUs without running them: the binaries' SHA-256 against the SBOM, their
formats, CPUs, exports and embedded lists against the modelDescription and the SBOM. One line
per check; the exit status is 1 when one fails.

Options:
  --out DIR         where to write <modelIdentifier>.fmu (default: <cargo target dir>/fmu)
  --variant NAME    package only this variant (a modelIdentifier, e.g. GimbalPlant)
  --platforms LIST  comma-separated FMI 3.0 platform tuples or FMI 2.0 folders (darwin64: both
                    macOS CPUs, merged into one universal library in FMI 2.0):{platforms}
                    Default `auto`: this machine's, plus every other whose toolchain is found
                    (one line on stderr says which toolchain builds each, or why none does).
                    `all`: every platform above. Naming a platform makes a missing toolchain
                    an error.
  --fmi LIST        which standards to package: 2, 3 or 2,3 (default 2,3)
  --features LIST   cargo features of the fmu crate to build with (e.g. panic-probe, a test-only
                    fault injection; see fmu/Cargo.toml)
  --glibc VERSION   link the Linux libraries against glibc VERSION; default {} whenever
                    cargo-zigbuild and zig are found (`cargo install --locked cargo-zigbuild`,
                    and `pip install ziglang` or CARGO_ZIGBUILD_ZIG_PATH), else the build
                    machine's glibc. Naming it makes a missing zig an error.
  --help            show this text",
        crate::cargo::GLIBC_BASELINE
    )
}

/// Which platforms to build.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Selection {
    /// This machine's, plus every other whose toolchain is found.
    #[default]
    Auto,
    /// Exactly these; a missing toolchain is an error.
    List(Vec<&'static Platform>),
}

#[derive(Debug, Default, PartialEq)]
pub struct Args {
    pub out: Option<PathBuf>,
    pub variant: Option<String>,
    pub platforms: Selection,
    pub features: Option<String>,
    pub glibc: Option<String>,
    /// `None`: both.
    pub standards: Option<Vec<Standard>>,
}

/// What build-fmu is asked to do.
#[derive(Debug, PartialEq)]
pub enum Command {
    /// Build and package (the options of [`parse_args`]).
    Build(Args),
    /// `verify FILE.fmu...`: check FMUs (see [`crate::verify`]).
    Verify(Vec<PathBuf>),
}

/// `Ok(None)`: `--help`.
pub fn parse_command(args: impl IntoIterator<Item = OsString>) -> Result<Option<Command>, String> {
    let mut args = args.into_iter().peekable();
    if args.peek().is_some_and(|a| a == "verify") {
        let files: Vec<PathBuf> = args.skip(1).map(PathBuf::from).collect();
        if files.is_empty() {
            return Err(format!(
                "verify needs the FMU files to check\n\n{}",
                usage()
            ));
        }
        if files.iter().any(|f| f == "--help" || f == "-h") {
            return Ok(None);
        }
        return Ok(Some(Command::Verify(files)));
    }
    Ok(parse_args(args)?.map(Command::Build))
}

/// `Ok(None)`: `--help`.
pub fn parse_args(args: impl IntoIterator<Item = OsString>) -> Result<Option<Args>, String> {
    let mut parsed = Args::default();
    let mut args = args.into_iter();
    while let Some(arg) = args.next() {
        let arg = arg.to_string_lossy().into_owned();
        let mut value = |name: &str| {
            args.next()
                .map(|v| v.to_string_lossy().into_owned())
                .ok_or_else(|| format!("{name} needs a value\n\n{}", usage()))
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
                "--target is replaced by --platforms (e.g. --platforms x86_64-linux,win64)\n\n{}",
                usage()
            ))
            }
            "--glibc" => parsed.glibc = Some(parse_glibc(&value("--glibc")?)?),
            other => return Err(format!("unknown argument '{other}'\n\n{}", usage())),
        }
    }
    Ok(Some(parsed))
}

fn parse_glibc(v: &str) -> Result<String, String> {
    let valid = v.split('.').count() == 2
        && v.split('.')
            .all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
    if !valid {
        return Err(format!(
            "--glibc: '{v}' is not a glibc version such as 2.28\n\n{}",
            usage()
        ));
    }
    Ok(v.to_owned())
}

fn parse_platforms(list: &str) -> Result<Selection, String> {
    match list {
        "auto" => return Ok(Selection::Auto),
        "all" => return Ok(Selection::List(PLATFORMS.iter().collect())),
        _ => {}
    }
    let mut chosen: Vec<&'static Platform> = Vec::new();
    for name in list.split(',').map(str::trim) {
        let platforms = platform::named(name);
        if platforms.is_empty() {
            return Err(format!(
                "--platforms: '{name}' is not a platform build-fmu builds; choose from {} (or auto, all)",
                platform::names().join(", ")
            ));
        }
        for p in platforms {
            if !chosen.contains(&p) {
                chosen.push(p);
            }
        }
    }
    // In the table's order, which is the order of the FMUs' binaries.
    chosen.sort_by_key(|p| PLATFORMS.iter().position(|q| q == *p));
    Ok(Selection::List(chosen))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[&str]) -> Result<Option<Args>, String> {
        parse_args(list.iter().map(OsString::from))
    }

    fn tuples(selection: &Selection) -> Vec<&'static str> {
        match selection {
            Selection::Auto => vec!["auto"],
            Selection::List(list) => list.iter().map(|p| p.tuple).collect(),
        }
    }

    #[test]
    fn arguments() {
        assert_eq!(args(&[]), Ok(Some(Args::default())));
        let fmi = |list: &str| args(&["--fmi", list]).map(|a| a.unwrap().standards);
        assert_eq!(fmi("3"), Ok(Some(vec![Standard::Fmi3])));
        assert_eq!(args(&["--help"]), Ok(None));
        let parsed = args(&["--out", "d", "--variant", "GimbalPlant"])
            .unwrap()
            .unwrap();
        assert_eq!(parsed.out, Some(PathBuf::from("d")));
        assert_eq!(parsed.variant.as_deref(), Some("GimbalPlant"));
        let features = args(&["--features", "panic-probe"]).unwrap().unwrap();
        assert_eq!(features.features.as_deref(), Some("panic-probe"));
        assert!(args(&["--target", "x86_64-pc-windows-gnu"])
            .unwrap_err()
            .contains("replaced by --platforms"));
        assert!(args(&["--out"])
            .unwrap_err()
            .contains("--out needs a value"));
        assert!(args(&["--frobnicate"])
            .unwrap_err()
            .contains("unknown argument '--frobnicate'"));
        let glibc = args(&["--glibc", "2.28"]).unwrap().unwrap().glibc;
        assert_eq!(glibc.as_deref(), Some("2.28"));
        for bad in ["2", "2.28.1", "two.28", "2."] {
            let err = args(&["--glibc", bad]).unwrap_err();
            assert!(err.contains("is not a glibc version"), "{bad}: {err}");
        }
    }

    #[test]
    fn verify_takes_the_fmus_after_it() {
        let command = |list: &[&str]| parse_command(list.iter().map(OsString::from));
        assert_eq!(
            command(&["verify", "a.fmu", "b.fmu"]),
            Ok(Some(Command::Verify(vec!["a.fmu".into(), "b.fmu".into()])))
        );
        assert!(command(&["verify"])
            .unwrap_err()
            .contains("needs the FMU files"));
        assert_eq!(command(&["verify", "--help"]), Ok(None));
        assert_eq!(
            command(&["--out", "d"]),
            Ok(Some(Command::Build(Args {
                out: Some("d".into()),
                ..Args::default()
            })))
        );
    }

    #[test]
    fn platforms_by_tuple_or_fmi2_folder_in_table_order() {
        let platforms = |list: &str| args(&["--platforms", list]).map(|a| a.unwrap().platforms);
        assert_eq!(tuples(&platforms("auto").unwrap()), ["auto"]);
        assert_eq!(
            platforms("all").unwrap(),
            Selection::List(PLATFORMS.iter().collect())
        );
        assert_eq!(
            tuples(&platforms("win64,linux64").unwrap()),
            ["x86_64-linux", "x86_64-windows"]
        );
        assert_eq!(
            tuples(&platforms("darwin64,aarch64-darwin").unwrap()),
            ["x86_64-darwin", "aarch64-darwin"]
        );
        let bad = platforms("linux64,win32").unwrap_err();
        assert!(
            bad.contains("'win32' is not a platform") && bad.contains("aarch64-linux"),
            "{bad}"
        );
        assert!(usage().contains("aarch64-darwin"));
    }
}
