//! `cargo run --release -p build-fmu -- [--out DIR] [--variant NAME] [--platforms LIST] [--glibc V]`
//!
//! Builds the FMUs' library (the cdylib of each standard, see [`standard`]) for every platform
//! of the table in [`platform`] whose toolchain is found ([`cargo`]), and writes one FMI 2.0
//! FMU per variant to `<out>/` and one FMI 3.0 FMU per variant to `<out>/fmi3/`, each carrying
//! all platforms ([`package`]) and the notices of everything they link ([`licenses`]), plus the
//! SSP of the loop ([`ssp`]). `modelDescription.xml` and
//! `documentation/index.html` come from the `fmu` crate linked into this tool (never from
//! loading the built library), so they always match the binaries built from the same source.

use std::env;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{self, ExitCode};
use std::time::Instant;

mod auditable;
mod cargo;
mod cli;
mod deps;
mod licenses;
mod macho;
mod mingw_link;
mod package;
mod platform;
mod sbom;
mod ssp;
mod standard;
mod verify;

use cli::{Args, Command, Selection};
use gimbal_fmu::variants::VARIANTS;
use gimbal_fmu::VariantEntry;
use package::Library;
use standard::Standard;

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

/// The plans of the platforms to build: one line on stderr per platform says which toolchain
/// builds it, or why it is not built.
fn plans(selection: &Selection, glibc: Option<&str>) -> Result<Vec<cargo::Plan>, String> {
    let tools = cargo::Tools::find();
    let host = platform::host();
    let mut plans = Vec::new();
    for p in platform::PLATFORMS {
        let asked = match selection {
            Selection::Auto => None,
            Selection::List(list) => Some(list.contains(&p)),
        };
        if asked == Some(false) {
            continue;
        }
        let is_host = host == Some(p);
        // Outside Linux, --glibc concerns only the Linux libraries cross-built here.
        let glibc = glibc.filter(|_| p.os() == "linux");
        match cargo::plan(p, &tools, glibc, is_host) {
            Ok(plan) => {
                eprintln!("build-fmu: {}: building with {}", p.tuple, plan.describe());
                plans.push(plan);
            }
            Err(why) if asked == Some(true) || is_host => {
                return Err(format!("{} cannot be built here: {why}", p.tuple))
            }
            Err(why) => eprintln!("build-fmu: {}: not built: {why}", p.tuple),
        }
    }
    if plans.is_empty() {
        return Err("no platform to build".into());
    }
    Ok(plans)
}

/// Runs a cargo build, saying what runs and, when it fails, what may be missing.
fn run_build(mut command: process::Command, hint: &str) -> Result<(), String> {
    let shown = format!(
        "{} {}",
        command.get_program().to_string_lossy(),
        command
            .get_args()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ")
    );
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

/// Every platform's library of `standard` (`linked` says what each links), serving `variants`.
fn build_libraries(
    build: &cargo::Build,
    linked: &[deps::Linked],
    standard: Standard,
    variants: &[&'static VariantEntry],
) -> Result<Vec<Library>, String> {
    let ids: Vec<(&str, &str)> = variants
        .iter()
        .map(|e| (e.model_identifier, standard.identity(e)))
        .collect();
    let mut libraries = Vec::new();
    for l in linked {
        let plan = l.plan;
        plan.prepare(build.target_dir)?;
        let object = auditable::object_file(plan.platform, &l.crates, &ids)?;
        // Named by its content: a new list changes the link arguments, so cargo links anew.
        let object_path = build.target_dir.join("gimbal-fmu-audit").join(format!(
            "{}-{}-{}.o",
            plan.platform.tuple,
            standard.lib_name(),
            &sbom::sha256(&object)[..16]
        ));
        package::write_file(&object_path, &object)?;
        let command = plan.command(
            &cargo::Build {
                object: &object_path,
                ..*build
            },
            standard,
        );
        let started = Instant::now();
        run_build(command, &plan.hint())?;
        let bytes = package::read_library(&plan.library(build.target_dir, standard))?;
        let needs = match package::glibc_needed(&bytes) {
            Some((a, b)) => format!(", needs glibc {a}.{b} or newer"),
            None if plan.platform.os() == "linux" => ", names no versioned glibc symbol".into(),
            None => String::new(),
        };
        eprintln!(
            "build-fmu: {} FMI {} library built in {:.0} s{needs}",
            plan.platform.tuple,
            standard.version(),
            started.elapsed().as_secs_f64()
        );
        libraries.push(Library {
            platform: plan.platform,
            bytes,
        });
    }
    Ok(libraries)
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
    let plans = plans(&args.platforms, args.glibc.as_deref())?;
    let target_dir = cargo::target_dir(root)?;
    let out = args.out.unwrap_or_else(|| target_dir.join("fmu"));
    let standards = args.standards.unwrap_or_else(|| Standard::ALL.to_vec());
    let features = Standard::cargo_features(args.features.as_deref());
    let cargo_home = cargo::cargo_home()?;
    let build = cargo::Build {
        root,
        target_dir: &target_dir,
        cargo_home: &cargo_home,
        features: &features,
        object: Path::new(""),
    };
    for &standard in &standards {
        let linked = deps::linked_by(root, standard, &plans)?;
        let libraries = build_libraries(&build, &linked, standard, &variants)?;
        let binaries = package::binaries(standard, &libraries)?;
        let licenses = licenses::documents(root, standard, &linked)?;
        let dir = standard.out_dir(&out);
        fs::create_dir_all(&dir).map_err(|e| {
            format!(
                "cannot create the output folder {}: {e}. Choose another with --out DIR",
                dir.display()
            )
        })?;
        for entry in &variants {
            let path = dir.join(format!("{}.fmu", entry.model_identifier));
            let sbom = sbom::document(entry, standard, &binaries, &linked);
            package::write_atomically(&path, |partial| {
                package::write_fmu(partial, entry, standard, &binaries, &sbom, &licenses)
            })?;
            let size = fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let folders: Vec<&str> = binaries.iter().map(|b| b.folder).collect();
            println!(
                "{:<18} FMI {}  {}  {size} bytes  {} variables  {}  {}",
                entry.model_identifier,
                standard.version(),
                path.display(),
                (entry.variable_count)(),
                folders.join("+"),
                standard.token(entry)
            );
        }
    }
    if standards.contains(&Standard::Fmi2) {
        write_system(&out, &variants)?;
    }
    Ok(())
}

/// The SSP of [`ssp::COMPONENTS`], from the FMI 2.0 FMUs just written (the SSP masters tested
/// run FMI 2.0), when all of them were packaged.
fn write_system(out: &Path, variants: &[&'static VariantEntry]) -> Result<(), String> {
    let mut components = Vec::new();
    for (name, id) in ssp::COMPONENTS {
        match variants.iter().find(|e| e.model_identifier == id) {
            Some(entry) => components.push(ssp::Component::new(name, entry)),
            None => return Ok(()),
        }
    }
    let fmus = components
        .iter()
        .map(|c| {
            let p = out.join(format!("{}.fmu", c.entry.model_identifier));
            fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let path = out.join(format!("{}.ssp", ssp::SYSTEM_NAME));
    package::write_atomically(&path, |partial| {
        package::write_ssp(partial, &components, &fmus)
    })?;
    let size = fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let names: Vec<&str> = components.iter().map(|c| c.name).collect();
    println!(
        "{:<18} {}  {size} bytes  {}, connected by name",
        ssp::SYSTEM_NAME,
        path.display(),
        names.join(" + ")
    );
    Ok(())
}

/// `verify FILE.fmu...`: one line per check on stdout; failure when one fails.
fn verify(paths: &[PathBuf]) -> ExitCode {
    let mut report = verify::Report::default();
    for path in paths {
        verify::verify(path, &mut report);
    }
    for line in &report.lines {
        println!("{line}");
    }
    if report.failed {
        let failed = report
            .lines
            .iter()
            .filter(|l| l.starts_with("FAIL"))
            .count();
        eprintln!(
            "build-fmu: verify: {failed} of {} checks failed (the lines with FAIL): those FMUs are \
             not what they say they are; do not load them, ask their sender for a new copy",
            report.lines.len()
        );
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn main() -> ExitCode {
    if let Some(status) = mingw_link::run_if_linker() {
        return status;
    }
    match cli::parse_command(env::args_os().skip(1)) {
        Ok(None) => {
            println!("{}", cli::usage());
            ExitCode::SUCCESS
        }
        Ok(Some(Command::Verify(paths))) => verify(&paths),
        Ok(Some(Command::Build(args))) => match run(args) {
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

    #[test]
    fn the_ssp_components_are_variants() {
        for (_, id) in ssp::COMPONENTS {
            assert!(
                VARIANTS.iter().any(|e| e.model_identifier == id),
                "{id} is no variant"
            );
        }
    }

    #[test]
    fn asking_for_a_platform_without_its_toolchain_is_an_error_that_says_why() {
        let asked = Selection::List(platform::named("aarch64-darwin"));
        match plans(&asked, None) {
            Ok(found) => assert_eq!(found[0].platform.tuple, "aarch64-darwin"),
            Err(why) => assert!(
                why.contains("aarch64-darwin cannot be built here")
                    && (why.contains("install") || why.contains("needs LLD")),
                "{why}"
            ),
        }
        let host_only = Selection::List(platform::host().into_iter().collect());
        let host = plans(&host_only, None).unwrap();
        assert_eq!(host.len(), 1);
    }
}
