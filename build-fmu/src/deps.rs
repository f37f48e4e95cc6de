//! The crates a library links, as one graph that `documentation/licenses/`, the SBOM and the
//! dependency list inside each binary are all written from.
//!
//! A graph is walked from workspace packages (`roots`) through a `cargo metadata` document:
//! the normal (not build, not dev) dependencies, transitively, without proc-macros (they run in
//! the compiler and link nothing). Each crate carries its Cargo.lock checksum, the SHA-256 of
//! the `.crate` file cargo downloaded, where the lock file has one.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

use crate::cargo::{self, Plan};
use crate::standard::Standard;

/// What one platform's library of a standard links.
pub struct Linked<'a> {
    pub plan: &'a Plan,
    /// The library's package and every crate it links.
    pub crates: Graph,
    /// The crates.io crates of the standard library, where its source is installed (else
    /// empty): the graph of std and panic_unwind in the source's own workspace.
    pub std: Graph,
    /// The compiler's `rustc --version`, whose standard library is linked.
    pub rustc: String,
}

/// What a build of the standard library links (-Zbuild-std=std,panic_unwind).
const STD_ROOTS: [&str; 2] = ["std", "panic_unwind"];

/// What `standard`'s library links on each platform of `plans`, for the workspace at `root`.
pub fn linked_by<'a>(
    root: &Path,
    standard: Standard,
    plans: &'a [Plan],
) -> Result<Vec<Linked<'a>>, String> {
    let sums = checksums(&root.join("Cargo.lock"))?;
    plans
        .iter()
        .map(|plan| {
            let metadata = cargo::metadata_with_deps(root, plan.platform.rust_target)?;
            let std = match plan.std_source() {
                Some(source) => linked(
                    &cargo::json_of(plan.std_metadata(&source))?,
                    &STD_ROOTS,
                    &checksums(&source.join("library/Cargo.lock"))?,
                )?,
                None => Graph::default(),
            };
            Ok(Linked {
                plan,
                crates: linked(&metadata, &[standard.package()], &sums)?,
                std,
                rustc: plan.rustc_version()?,
            })
        })
        .collect()
}

/// One crate of a graph.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Crate {
    pub name: String,
    pub version: String,
    /// cargo's source id (`registry+https://...`, `git+...`); `None` for a workspace member.
    pub source: Option<String>,
    /// The SPDX expression of its `license` field (cargo's old `/` separator read as `OR`);
    /// `None` when it has none.
    pub license: Option<String>,
    /// The folder of its Cargo.toml (its license files are there).
    pub dir: PathBuf,
    /// The SHA-256 of its `.crate` file, from the Cargo.lock that pins it.
    pub checksum: Option<String>,
    /// The crates it links directly, as indices into [`Graph::crates`].
    pub dependencies: Vec<usize>,
}

impl Crate {
    /// The package URL of a crates.io crate (`pkg:cargo/NAME@VERSION`); `None` for the
    /// workspace's own crates, which crates.io does not serve.
    pub fn purl(&self) -> Option<String> {
        self.source
            .as_ref()
            .map(|_| format!("pkg:cargo/{}@{}", self.name, self.version))
    }
}

/// The crates one library links, sorted by name and version, with the edges between them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Graph {
    pub crates: Vec<Crate>,
    /// The indices of the packages the walk started from.
    pub roots: Vec<usize>,
}

/// Cargo.lock's `checksum` of every registry package, keyed by (name, version).
pub type Checksums = BTreeMap<(String, String), String>;

/// The checksums of the Cargo.lock at `path`.
pub fn checksums(path: &Path) -> Result<Checksums, String> {
    let text =
        fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let lock: toml::Table = text
        .parse()
        .map_err(|e| format!("{} is no TOML lock file: {e}", path.display()))?;
    let packages = lock.get("package").and_then(|p| p.as_array());
    let mut sums = Checksums::new();
    for p in packages.into_iter().flatten() {
        let field = |k: &str| p.get(k).and_then(|v| v.as_str()).map(str::to_owned);
        if let (Some(name), Some(version), Some(sum)) =
            (field("name"), field("version"), field("checksum"))
        {
            sums.insert((name, version), sum);
        }
    }
    Ok(sums)
}

/// The SPDX expression of a Cargo `license` field: `MIT/Apache-2.0` (deprecated) is
/// `MIT OR Apache-2.0`.
fn spdx(license: &str) -> String {
    license
        .split('/')
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(" OR ")
}

/// The graph the workspace packages `roots` link, from a `cargo metadata` JSON document.
pub fn linked(
    metadata: &serde_json::Value,
    roots: &[&str],
    checksums: &Checksums,
) -> Result<Graph, String> {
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
    let proc_macro = |p: &serde_json::Value| {
        p["targets"].as_array().into_iter().flatten().any(|t| {
            t["kind"]
                .as_array()
                .is_some_and(|k| k.iter().any(|k| k == "proc-macro"))
        })
    };
    // The linked dependencies of each package reached, by package id.
    let mut edges: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    let mut root_ids = Vec::new();
    for root in roots {
        let id = packages
            .values()
            .find(|p| p["name"] == *root && p["source"].is_null())
            .and_then(|p| p["id"].as_str())
            .ok_or_else(|| format!("cargo metadata names no package {root}"))?;
        root_ids.push(id);
    }
    let mut stack = root_ids.clone();
    while let Some(id) = stack.pop() {
        if edges.contains_key(id) {
            continue;
        }
        let mut linked = BTreeSet::new();
        let deps = nodes.get(id).and_then(|n| n["deps"].as_array());
        for dep in deps.into_iter().flatten() {
            let normal = dep["dep_kinds"]
                .as_array()
                .is_some_and(|kinds| kinds.iter().any(|k| k["kind"].is_null()));
            let Some(dep_id) = dep["pkg"].as_str() else {
                continue;
            };
            if normal && packages.get(dep_id).is_some_and(|p| !proc_macro(p)) {
                linked.insert(dep_id);
                stack.push(dep_id);
            }
        }
        edges.insert(id, linked);
    }
    let text = |p: &serde_json::Value, k: &str| p[k].as_str().unwrap_or_default().to_owned();
    let mut crates: Vec<(&str, Crate)> = edges
        .keys()
        .map(|&id| {
            let p = packages[id];
            let (name, version) = (text(p, "name"), text(p, "version"));
            let manifest = PathBuf::from(text(p, "manifest_path"));
            let crate_ = Crate {
                checksum: checksums.get(&(name.clone(), version.clone())).cloned(),
                name,
                version,
                source: p["source"].as_str().map(str::to_owned),
                license: p["license"].as_str().map(spdx),
                dir: manifest.parent().map(Path::to_path_buf).unwrap_or_default(),
                dependencies: Vec::new(),
            };
            (id, crate_)
        })
        .collect();
    crates.sort_by(|a, b| a.1.cmp(&b.1));
    let index: BTreeMap<&str, usize> = crates.iter().enumerate().map(|(i, c)| (c.0, i)).collect();
    for (id, c) in &mut crates {
        c.dependencies = edges[*id].iter().map(|d| index[d]).collect();
        c.dependencies.sort_unstable();
    }
    Ok(Graph {
        roots: root_ids.iter().map(|id| index[id]).collect(),
        crates: crates.into_iter().map(|(_, c)| c).collect(),
    })
}

impl Graph {
    /// The crates that are not the workspace's own (crates.io's, git's).
    pub fn foreign(&self) -> impl Iterator<Item = &Crate> {
        self.crates.iter().filter(|c| c.source.is_some())
    }
}

/// The crates of several graphs (each platform's), each (name, version) once, sorted.
pub fn union<'a>(crates: impl IntoIterator<Item = &'a Crate>) -> Vec<&'a Crate> {
    let unique: BTreeMap<(&str, &str), &Crate> = crates
        .into_iter()
        .map(|c| ((c.name.as_str(), c.version.as_str()), c))
        .collect();
    unique.into_values().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_walk_keeps_normal_dependencies_and_drops_build_dev_and_proc_macro_ones() {
        let lib = |kind: &str| serde_json::json!([{ "kind": kind }]);
        let metadata = serde_json::json!({
            "packages": [
                { "id": "top", "name": "gimbal-fmi2", "version": "0.1.0", "license": "MIT",
                  "source": null, "manifest_path": "/w/Cargo.toml", "targets": [] },
                { "id": "a", "name": "a", "version": "1.0.0", "license": "MIT/Apache-2.0", "source": "registry",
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
        let sums = Checksums::from([(("a".into(), "1.0.0".into()), "abc".into())]);
        let graph = linked(&metadata, &["gimbal-fmi2"], &sums).unwrap();
        let names: Vec<&str> = graph.crates.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["a", "b", "gimbal-fmi2"]);
        assert_eq!(graph.roots, [2]);
        assert_eq!(graph.crates[2].dependencies, [0]);
        assert_eq!(graph.crates[0].dependencies, [1]);
        assert_eq!(graph.crates[0].dir, Path::new("/r/a-1.0.0"));
        assert_eq!(
            graph.crates[0].license.as_deref(),
            Some("MIT OR Apache-2.0")
        );
        assert_eq!(graph.crates[0].checksum.as_deref(), Some("abc"));
        assert_eq!(graph.crates[0].purl().as_deref(), Some("pkg:cargo/a@1.0.0"));
        assert_eq!(graph.crates[1].license, None);
        assert_eq!(graph.crates[2].purl(), None);
        assert_eq!(graph.foreign().count(), 2);
        assert!(linked(&metadata, &["nope"], &sums).is_err());
    }

    #[test]
    fn checksums_come_from_the_workspace_lock_file() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let sums = checksums(&root.join("Cargo.lock")).unwrap();
        let (_, sum) = sums
            .iter()
            .find(|((name, _), _)| name == "serde")
            .expect("serde is locked");
        assert_eq!(sum.len(), 64, "{sum}");
        assert!(sum.bytes().all(|b| b.is_ascii_hexdigit()));
    }
}
