//! `documentation/licenses/` of every FMU (FMI 2.0 section 2.3, FMI 3.0 section 2.5: "licenses
//! ... entry point license.{txt,html}"): the notices of everything the binaries link
//! statically, which the MIT and Apache-2.0 licenses ask to travel with them.
//!
//! - this project's license (LICENSE-MIT, LICENSE-APACHE at the repository root);
//! - every crate linked into the library: the normal (not build, not dev) dependencies of the
//!   standard's cdylib package that are not proc-macros, as `cargo metadata --filter-platform`
//!   resolves them for each platform built, with the license files the crate ships;
//! - the Rust standard library, with the notice its toolchain ships (rustup's
//!   `share/doc/rust/COPYRIGHT-library.html`, Debian's `COPYRIGHT`), and, where its source is
//!   installed (Debian's rust-web-src, which `-Zbuild-std` builds from), the crates.io crates it
//!   links: `cargo metadata` of that source with all features (those of `-Zbuild-std`'s
//!   backtrace and unwinding among them) for the target, walked from std and panic_unwind.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

use crate::deps::{self, Crate, Linked};
use crate::standard::Standard;

/// A file of `documentation/licenses/`: its path there and its bytes.
pub type Document = (String, Vec<u8>);

/// The project's license files, at the repository root.
const PROJECT_LICENSES: [&str; 2] = ["LICENSE-MIT", "LICENSE-APACHE"];

/// Whether a file of a crate's folder is a license or notice file.
fn is_license_file(name: &str) -> bool {
    let upper = name.to_ascii_uppercase();
    [
        "LICENSE",
        "LICENCE",
        "COPYING",
        "NOTICE",
        "COPYRIGHT",
        "UNLICENSE",
    ]
    .iter()
    .any(|p| upper.starts_with(p))
}

/// The license files directly in `dir`, sorted.
pub fn license_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| is_license_file(&n.to_string_lossy()))
        })
        .collect();
    files.sort();
    files
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// Every document of `documentation/licenses/` for `standard`'s FMUs built with `plans`.
pub fn documents(
    root: &Path,
    standard: Standard,
    linked: &[Linked],
) -> Result<Vec<Document>, String> {
    let crates = deps::union(linked.iter().flat_map(|l| l.crates.foreign()));
    let std_crates = deps::union(linked.iter().flat_map(|l| l.std.foreign()));
    let mut docs: Vec<Document> = Vec::new();
    for name in PROJECT_LICENSES {
        docs.push((name.to_owned(), read(&root.join(name))?));
    }
    let mut index = format!(
        "Licenses of gimbal-fmu {} and of everything its binaries link statically\n\n\
         gimbal-fmu (the crates model, fmu and {}): {}, {}.\n\
         See LICENSE-MIT and LICENSE-APACHE.\n\n\
         Crates linked into binaries/*/ (cargo metadata of {} for {}), each with the license\n\
         files it ships, in crates/<name>-<version>/:\n\n",
        env!("CARGO_PKG_VERSION"),
        standard.package(),
        env!("CARGO_PKG_LICENSE"),
        concat!("Copyright (c) 2026 ", env!("CARGO_PKG_AUTHORS")),
        standard.package(),
        linked
            .iter()
            .map(|l| l.plan.platform.rust_target)
            .collect::<Vec<_>>()
            .join(", ")
    );
    add_crates(&crates, &mut index, &mut docs)?;
    index +=
        "\nThe Rust standard library (std, core, alloc, panic_unwind), linked statically: MIT OR \
              Apache-2.0, with the notices its toolchain ships in rust/";
    if std_crates.is_empty() {
        index += ":\n\n";
    } else {
        index += ", and the crates.io crates it links (cargo metadata of the standard library's \
                  source, all features) in crates/:\n\n";
        add_crates(&std_crates, &mut index, &mut docs)?;
        index += "\n";
    }
    let mut std_files: BTreeSet<(String, PathBuf)> = BTreeSet::new();
    for l in linked {
        std_files.extend(l.plan.rust_notices());
    }
    for (name, path) in std_files {
        index += &format!("  rust/{name}\n");
        docs.push((format!("rust/{name}"), read(&path)?));
    }
    docs.insert(0, ("license.txt".to_owned(), index.into_bytes()));
    Ok(docs)
}

/// One line per crate in the index, and its license files under `crates/<name>-<version>/`.
fn add_crates(
    crates: &[&Crate],
    index: &mut String,
    docs: &mut Vec<Document>,
) -> Result<(), String> {
    for c in crates {
        let folder = format!("crates/{}-{}", c.name, c.version);
        let license = c.license.as_deref().unwrap_or("(no license field)");
        *index += &format!(
            "  {:<16} {:<10} {license:<32} {folder}/\n",
            c.name, c.version
        );
        if docs
            .iter()
            .any(|(name, _)| name.starts_with(&format!("{folder}/")))
        {
            continue; // linked by both the crates and the standard library
        }
        let files = license_files(&c.dir);
        if files.is_empty() {
            return Err(format!(
                "the crate {} {} ({}) ships no license file in {}: its notice cannot travel \
                 with the FMUs",
                c.name,
                c.version,
                license,
                c.dir.display()
            ));
        }
        for file in files {
            let name = file.file_name().unwrap_or_default().to_string_lossy();
            docs.push((format!("{folder}/{name}"), read(&file)?));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn license_file_names() {
        for name in [
            "LICENSE",
            "LICENSE-MIT.md",
            "license-apache.txt",
            "COPYING",
            "UNLICENSE",
        ] {
            assert!(is_license_file(name), "{name}");
        }
        assert!(!is_license_file("README.md") && !is_license_file("Cargo.toml"));
    }
}
