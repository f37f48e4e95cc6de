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

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

use crate::cargo::{self, Plan};
use crate::standard::Standard;

/// A file of `documentation/licenses/`: its path there and its bytes.
pub type Document = (String, Vec<u8>);

/// What a build of the standard library links (-Zbuild-std=std,panic_unwind).
const STD_ROOTS: [&str; 2] = ["std", "panic_unwind"];
/// The project's license files, at the repository root.
const PROJECT_LICENSES: [&str; 2] = ["LICENSE-MIT", "LICENSE-APACHE"];

#[derive(Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Crate {
    name: String,
    version: String,
    license: String,
    dir: PathBuf,
}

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

/// The crates.io crates that the workspace packages `roots` link, from a `cargo metadata` JSON
/// document: their normal dependencies, transitively, without proc-macros.
fn linked_crates(metadata: &serde_json::Value, roots: &[&str]) -> Result<Vec<Crate>, String> {
    let packages: BTreeMap<&str, &serde_json::Value> = metadata["packages"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some((p["id"].as_str()?, p)))
        .collect();
    let nodes: BTreeMap<&str, &serde_json::Value> = metadata["resolve"]["nodes"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|n| Some((n["id"].as_str()?, n)))
        .collect();
    let mut stack = Vec::new();
    for root in roots {
        let id = packages
            .values()
            .find(|p| p["name"] == *root && p["source"].is_null())
            .and_then(|p| p["id"].as_str())
            .ok_or_else(|| format!("cargo metadata names no package {root}"))?;
        stack.push(id);
    }
    let proc_macro = |p: &serde_json::Value| {
        p["targets"].as_array().into_iter().flatten().any(|t| {
            t["kind"]
                .as_array()
                .is_some_and(|k| k.iter().any(|k| k == "proc-macro"))
        })
    };
    let mut seen = BTreeSet::new();
    while let Some(id) = stack.pop() {
        if !seen.insert(id) {
            continue;
        }
        let deps = nodes.get(id).and_then(|n| n["deps"].as_array());
        for dep in deps.into_iter().flatten() {
            let normal = dep["dep_kinds"]
                .as_array()
                .is_some_and(|kinds| kinds.iter().any(|k| k["kind"].is_null()));
            let Some(dep_id) = dep["pkg"].as_str() else {
                continue;
            };
            if normal && packages.get(dep_id).is_some_and(|p| !proc_macro(p)) {
                stack.push(dep_id);
            }
        }
    }
    let mut crates = Vec::new();
    for id in seen {
        let p = packages[id];
        if p["source"].is_null() {
            continue; // a workspace member: under its workspace's own license
        }
        let manifest = PathBuf::from(p["manifest_path"].as_str().unwrap_or_default());
        crates.push(Crate {
            name: p["name"].as_str().unwrap_or_default().to_owned(),
            version: p["version"].as_str().unwrap_or_default().to_owned(),
            license: p["license"]
                .as_str()
                .unwrap_or("(no license field)")
                .to_owned(),
            dir: manifest.parent().map(Path::to_path_buf).unwrap_or_default(),
        });
    }
    Ok(crates)
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// Every document of `documentation/licenses/` for `standard`'s FMUs built with `plans`.
pub fn documents(root: &Path, standard: Standard, plans: &[Plan]) -> Result<Vec<Document>, String> {
    let mut crates = BTreeSet::new();
    for plan in plans {
        let metadata = cargo::metadata_with_deps(root, plan.platform.rust_target)?;
        crates.extend(linked_crates(&metadata, &[standard.package()])?);
    }
    let mut std_crates = BTreeSet::new();
    for plan in plans {
        if let Some(command) = plan.std_metadata() {
            std_crates.extend(linked_crates(&cargo::json_of(command)?, &STD_ROOTS)?);
        }
    }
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
        plans
            .iter()
            .map(|p| p.platform.rust_target)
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
    for plan in plans {
        std_files.extend(plan.rust_notices());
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
    crates: &BTreeSet<Crate>,
    index: &mut String,
    docs: &mut Vec<Document>,
) -> Result<(), String> {
    for c in crates {
        let folder = format!("crates/{}-{}", c.name, c.version);
        *index += &format!(
            "  {:<16} {:<10} {:<32} {folder}/\n",
            c.name, c.version, c.license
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
                c.license,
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
    fn the_walk_keeps_normal_dependencies_and_drops_build_dev_and_proc_macro_ones() {
        let lib = |kind: &str| serde_json::json!([{ "kind": kind }]);
        let metadata = serde_json::json!({
            "packages": [
                { "id": "top", "name": "gimbal-fmi2", "source": null, "targets": [] },
                { "id": "a", "name": "a", "version": "1.0.0", "license": "MIT", "source": "registry",
                  "manifest_path": "/r/a-1.0.0/Cargo.toml", "targets": [] },
                { "id": "b", "name": "b", "version": "2.0.0", "source": "registry",
                  "manifest_path": "/r/b/Cargo.toml", "targets": [] },
                { "id": "derive", "name": "derive", "version": "1.0.0", "source": "registry",
                  "manifest_path": "/r/d/Cargo.toml", "targets": [{ "kind": ["proc-macro"] }] },
                { "id": "cc", "name": "cc", "version": "1.0.0", "source": "registry",
                  "manifest_path": "/r/cc/Cargo.toml", "targets": [] },
            ],
            "resolve": { "nodes": [
                { "id": "top", "deps": [
                    { "pkg": "a", "dep_kinds": [{ "kind": null }] },
                    { "pkg": "derive", "dep_kinds": [{ "kind": null }] },
                    { "pkg": "cc", "dep_kinds": lib("build") },
                ] },
                { "id": "a", "deps": [{ "pkg": "b", "dep_kinds": [{ "kind": null }, { "kind": "dev" }] }] },
                { "id": "b", "deps": [] },
            ] }
        });
        let crates = linked_crates(&metadata, &["gimbal-fmi2"]).unwrap();
        let names: Vec<&str> = crates.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        assert_eq!(crates[0].dir, Path::new("/r/a-1.0.0"));
        assert_eq!(crates[1].license, "(no license field)");
        assert!(linked_crates(&metadata, &["nope"]).is_err());
    }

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
