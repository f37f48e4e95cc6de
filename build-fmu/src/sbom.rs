//! `documentation/sbom.cdx.json` of every FMU: a CycloneDX 1.6 bill of materials, written from
//! the same dependency graphs ([`crate::deps`]) as the licenses and the binaries' `.dep-v0`.
//!
//! - the root (`metadata.component`): the FMU, its model identifier, version and GUID (FMI 2.0)
//!   or instantiationToken (FMI 3.0) as properties `fmi:guid` / `fmi:instantiationToken`;
//! - each binary (`type: file`, named by its path in the FMU): its SHA-256, and its platforms
//!   as `fmi:platform` properties (FMI 3.0 tuples; darwin64 holds two);
//! - every crate linked: crates.io's with purl `pkg:cargo/NAME@VERSION`, SPDX license and the
//!   SHA-256 of Cargo.lock; the workspace's own (no purl: crates.io does not serve them);
//! - the Rust standard library of each toolchain (`std`, version of its rustc), and the
//!   crates.io crates it links where its source says (see [`crate::licenses`]);
//! - `dependencies`: FMU -> binaries; each binary -> every crate it links (its platforms'
//!   builds, exactly) and std; each crate -> the crates it depends on, the union over the
//!   platforms (cfg-dependent dependencies differ between targets).
//!
//! No timestamp: the same commit gives the same bytes. The serial number is derived from the
//! rest of the document.

use std::collections::BTreeMap;

use gimbal_fmu::xml::guid_of;
use gimbal_fmu::VariantEntry;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use crate::deps::{Crate, Graph, Linked};
use crate::package::Binary;
use crate::standard::Standard;

/// Its path in the FMU.
pub const PATH: &str = "documentation/sbom.cdx.json";
/// The project's license, which the FMU and the workspace's crates are under.
const LICENSE: &str = env!("CARGO_PKG_LICENSE");

/// The lower-case hex SHA-256 of `bytes`.
pub fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// `bom-ref` of a crate: its purl, or `workspace:NAME@VERSION` for the workspace's own.
fn crate_ref(c: &Crate) -> String {
    c.purl()
        .unwrap_or_else(|| format!("workspace:{}@{}", c.name, c.version))
}

/// `bom-ref` of a binary: its path in the FMU.
pub fn file_ref(path: &str) -> String {
    format!("file:{path}")
}

/// The version of a `rustc --version` line (`rustc 1.96.0 (...)` -> `1.96.0`).
fn rust_version(rustc: &str) -> &str {
    rustc.split_whitespace().nth(1).unwrap_or(rustc)
}

/// How the `bom-ref` of a standard library begins.
pub const STD_REF_PREFIX: &str = "rust-std@";

fn std_ref(rustc: &str) -> String {
    format!("{STD_REF_PREFIX}{}", rust_version(rustc))
}

fn licenses(expression: Option<&str>) -> Value {
    match expression {
        Some(e) => json!([{ "expression": e }]),
        None => json!([]),
    }
}

/// Components and the refs each depends on, keyed by `bom-ref`.
#[derive(Default)]
struct Bom {
    components: BTreeMap<String, Value>,
    depends: BTreeMap<String, Vec<String>>,
}

impl Bom {
    /// `component`, depending on `depends_on`; a component already there (another platform's
    /// graph names it too) only gains the dependencies.
    fn add(&mut self, component: Value, depends_on: impl IntoIterator<Item = String>) {
        let r = component["bom-ref"].as_str().unwrap_or_default().to_owned();
        self.components.entry(r.clone()).or_insert(component);
        let list = self.depends.entry(r).or_default();
        list.extend(depends_on);
        list.sort();
        list.dedup();
    }

    /// Every crate of `graph`, named by `refer` (which maps the standard library's own crates
    /// to its std component, added before).
    fn add_graph(&mut self, graph: &Graph, refer: &dyn Fn(&Crate) -> String) {
        for c in &graph.crates {
            let r = refer(c);
            let deps: Vec<String> = c
                .dependencies
                .iter()
                .map(|&d| refer(&graph.crates[d]))
                .filter(|d| *d != r)
                .collect();
            let mut component = json!({
                "type": "library",
                "bom-ref": r,
                "name": c.name,
                "version": c.version,
                "licenses": licenses(c.license.as_deref()),
            });
            match c.purl() {
                Some(purl) => component["purl"] = json!(purl),
                None => {
                    component["description"] = json!("a crate of gimbal-fmu, this FMU's source")
                }
            }
            if let Some(sum) = &c.checksum {
                component["hashes"] = json!([{ "alg": "SHA-256", "content": sum }]);
            }
            self.add(component, deps);
        }
    }
}

/// The SBOM of `entry`'s FMU of `standard`, which carries `binaries`, built as `linked` says.
pub fn document(
    entry: &VariantEntry,
    standard: Standard,
    binaries: &[Binary],
    linked: &[Linked],
) -> String {
    let id = entry.model_identifier;
    let mut bom = Bom::default();
    let mut files = Vec::new();
    for binary in binaries {
        let path = binary.path(id);
        let mut properties = Vec::new();
        let mut depends = Vec::new();
        for l in linked
            .iter()
            .filter(|l| binary.platforms.contains(&l.plan.platform))
        {
            let p = l.plan.platform;
            properties.push(json!({ "name": "fmi:platform", "value": p.tuple }));
            properties.push(json!({ "name": "rust:target", "value": p.rust_target }));
            // Every crate this platform links, not only the roots: the crates' own relations
            // below are the union over the platforms (a crate that only one platform's build
            // links, as cpufeatures' libc on aarch64, is named by that platform's binaries only).
            depends.extend(l.crates.crates.iter().map(crate_ref));
            depends.push(std_ref(&l.rustc));
        }
        bom.add(
            json!({
                "type": "file",
                "bom-ref": file_ref(&path),
                "name": path,
                "hashes": [{ "alg": "SHA-256", "content": sha256(&binary.bytes) }],
                "properties": properties,
            }),
            depends,
        );
        files.push(file_ref(&path));
    }
    for l in linked {
        bom.add_graph(&l.crates, &crate_ref);
        let std = std_ref(&l.rustc);
        bom.add(
            json!({
                "type": "library",
                "bom-ref": std,
                "name": "std",
                "version": rust_version(&l.rustc),
                "description": format!(
                    "the Rust standard library (std, core, alloc, panic_unwind) of {}, linked \
                     statically", l.rustc
                ),
                "licenses": licenses(Some("MIT OR Apache-2.0")),
            }),
            [],
        );
        let in_std = |c: &Crate| match c.source {
            None => std.clone(),
            Some(_) => crate_ref(c),
        };
        bom.add_graph(&l.std, &in_std);
    }
    let root = json!({
        "type": "library",
        "bom-ref": "fmu",
        "name": id,
        "version": env!("CARGO_PKG_VERSION"),
        "description": format!("FMI {} FMU {id} of gimbal-fmu", standard.version()),
        "licenses": licenses(Some(LICENSE)),
        "properties": [
            { "name": "fmi:version", "value": standard.version() },
            { "name": format!("fmi:{}", standard.identity_name()), "value": standard.identity(entry) },
        ],
    });
    let mut dependencies = vec![json!({ "ref": "fmu", "dependsOn": files })];
    dependencies.extend(
        bom.depends
            .iter()
            .map(|(r, on)| json!({ "ref": r, "dependsOn": on })),
    );
    let mut document = json!({
        "bomFormat": "CycloneDX",
        "specVersion": "1.6",
        "version": 1,
        "metadata": {
            "tools": { "components": [{
                "type": "application",
                "name": "build-fmu",
                "version": env!("CARGO_PKG_VERSION"),
            }] },
            "component": root,
        },
        "components": bom.components.into_values().collect::<Vec<_>>(),
        "dependencies": dependencies,
    });
    let serial = guid_of(&document.to_string());
    document["serialNumber"] = json!(format!("urn:uuid:{}", serial.trim_matches(['{', '}'])));
    let mut text = serde_json::to_string_pretty(&document).expect("JSON values serialize");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refs_and_versions() {
        assert_eq!(
            rust_version("rustc 1.96.0 (ac68faa20 2026-05-25)"),
            "1.96.0"
        );
        assert_eq!(
            std_ref("rustc 1.95.0 (59807616e 2026-04-14)"),
            "rust-std@1.95.0"
        );
        assert_eq!(
            file_ref("binaries/linux64/A.so"),
            "file:binaries/linux64/A.so"
        );
        assert_eq!(
            sha256(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }
}
