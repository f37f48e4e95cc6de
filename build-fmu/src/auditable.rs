//! What each binary says about itself, in sections a scanner reads without running it:
//!
//! - [`DEP_SECTION`] `.dep-v0`: the crates the library links, in cargo-auditable's format
//!   (zlib-compressed JSON `{"format":1,"packages":[{"name","version","source","dependencies",
//!   "root"}]}`), which `cargo audit bin`, Trivy and Syft read;
//! - [`ID_SECTION`] `.fmi-id`: one line `<modelIdentifier> <GUID or instantiationToken>` per
//!   FMU the library serves, which `build-fmu verify` compares with the modelDescription.
//!
//! build-fmu writes both into one object file per platform and standard and links it into the
//! library (the way cargo-auditable does, with `object`): ELF sections that are not loaded
//! (no `SHF_ALLOC`, so `--gc-sections` keeps them), PE sections, and Mach-O sections of the
//! `__DATA` segment; on PE and Mach-O a symbol in each, which the link asks for (`-u`), keeps
//! them from being dead-stripped. The symbols are not exported.

use flate2::{write::ZlibEncoder, Compression};
use object::write::{Object, StandardSegment, Symbol, SymbolSection};
use object::{
    Architecture, BinaryFormat, Endianness, SectionFlags, SectionKind, SymbolFlags, SymbolKind,
    SymbolScope,
};
use std::io::Write;

use crate::deps::Graph;
use crate::platform::Platform;

/// cargo-auditable's section (Mach-O: `__DATA,.dep-v0`).
pub const DEP_SECTION: &str = ".dep-v0";
/// The FMUs a library serves (at most 8 characters, as PE section names in images are).
pub const ID_SECTION: &str = ".fmi-id";
/// The symbols that keep the sections: cargo-auditable's, and ours.
const SYMBOLS: [(&str, &str); 2] = [
    (DEP_SECTION, "AUDITABLE_VERSION_INFO"),
    (ID_SECTION, "GIMBAL_FMI_IDS"),
];

/// The binary format of a platform's libraries.
pub fn format(platform: &Platform) -> BinaryFormat {
    match platform.os() {
        "windows" => BinaryFormat::Coff,
        "darwin" => BinaryFormat::MachO,
        _ => BinaryFormat::Elf,
    }
}

/// The CPU of a platform's libraries.
pub fn architecture(platform: &Platform) -> Result<Architecture, String> {
    match platform.tuple.split('-').next() {
        Some("x86_64") => Ok(Architecture::X86_64),
        Some("aarch64") => Ok(Architecture::Aarch64),
        _ => Err(format!(
            "build-fmu knows no object file format for {}: add its CPU to auditable::architecture",
            platform.tuple
        )),
    }
}

/// The cargo-auditable JSON of `graph` (its packages in the graph's order), uncompressed.
pub fn dependency_json(graph: &Graph) -> serde_json::Value {
    let packages: Vec<serde_json::Value> = graph
        .crates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let source = match c.source.as_deref() {
                None => "local",
                Some(s)
                    if s.starts_with("registry+https://github.com/rust-lang/crates.io-index") =>
                {
                    "crates.io"
                }
                Some(s) if s.starts_with("git+") => "git",
                Some(_) => "registry",
            };
            let mut package = serde_json::json!({
                "name": c.name,
                "version": c.version,
                "source": source,
            });
            if !c.dependencies.is_empty() {
                package["dependencies"] = serde_json::json!(c.dependencies);
            }
            if graph.roots.contains(&i) {
                package["root"] = serde_json::json!(true);
            }
            package
        })
        .collect();
    serde_json::json!({ "format": 1, "packages": packages })
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = ZlibEncoder::new(Vec::new(), Compression::best());
    encoder
        .write_all(bytes)
        .expect("writing into a Vec cannot fail");
    encoder.finish().expect("writing into a Vec cannot fail")
}

/// The object file to link into `platform`'s library: the sections of this module, with
/// `graph`'s dependency list and the `ids` (`(modelIdentifier, GUID or token)`).
pub fn object_file(
    platform: &Platform,
    graph: &Graph,
    ids: &[(&str, &str)],
) -> Result<Vec<u8>, String> {
    let deps = zlib(dependency_json(graph).to_string().as_bytes());
    let ids: String = ids
        .iter()
        .map(|(id, guid)| format!("{id} {guid}\n"))
        .collect();
    let format = format(platform);
    let mut file = Object::new(format, architecture(platform)?, Endianness::Little);
    for ((name, symbol), contents) in SYMBOLS.iter().zip([&deps[..], ids.as_bytes()]) {
        let segment = file.segment_name(StandardSegment::Data).to_vec();
        let section =
            file.add_section(segment, name.as_bytes().to_vec(), SectionKind::ReadOnlyData);
        if format == BinaryFormat::Elf {
            // Not SHF_ALLOC: not loaded, and never collected by --gc-sections.
            file.section_mut(section).flags = SectionFlags::Elf {
                sh_type: object::elf::SHT_PROGBITS,
                sh_flags: object::elf::SectionFlags(0),
            };
        }
        let offset = file.append_section_data(section, contents, 1);
        file.add_symbol(Symbol {
            name: symbol.as_bytes().to_vec(),
            value: offset,
            size: contents.len() as u64,
            kind: SymbolKind::Data,
            // Global for the link, never exported from the library.
            scope: SymbolScope::Linkage,
            weak: false,
            section: SymbolSection::Section(section),
            flags: SymbolFlags::None,
        });
    }
    file.write()
        .map_err(|e| format!("cannot write the {} object file: {e}", platform.tuple))
}

/// The linker arguments that keep the sections of the object, for a link by a C compiler
/// driver (`cc`: `-Wl,...`) or by LLD's Mach-O linker directly.
pub fn keep_arguments(platform: &Platform, direct_ld64: bool) -> Vec<String> {
    let mangle = |s: &str| match format(platform) {
        BinaryFormat::MachO => format!("_{s}"),
        _ => s.to_owned(),
    };
    SYMBOLS
        .iter()
        .flat_map(|(_, symbol)| match (format(platform), direct_ld64) {
            (BinaryFormat::MachO, true) => vec!["-u".to_owned(), mangle(symbol)],
            (BinaryFormat::MachO, false) => vec![format!("-Wl,-u,{}", mangle(symbol))],
            _ => vec![format!("-Wl,--undefined={symbol}")],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deps::Crate;
    use crate::platform::{named, PLATFORMS};
    use object::{Object as _, ObjectSection as _};

    fn graph() -> Graph {
        let c = |name: &str, source: Option<&str>, dependencies: Vec<usize>| Crate {
            name: name.into(),
            version: "1.0.0".into(),
            source: source.map(str::to_owned),
            license: Some("MIT".into()),
            dir: Default::default(),
            checksum: None,
            dependencies,
        };
        Graph {
            crates: vec![
                c(
                    "a",
                    Some("registry+https://github.com/rust-lang/crates.io-index"),
                    vec![],
                ),
                c("gimbal-fmi2", None, vec![0]),
            ],
            roots: vec![1],
        }
    }

    #[test]
    fn the_dependency_list_is_cargo_auditables() {
        let json = dependency_json(&graph());
        assert_eq!(
            json,
            serde_json::json!({ "format": 1, "packages": [
                { "name": "a", "version": "1.0.0", "source": "crates.io" },
                { "name": "gimbal-fmi2", "version": "1.0.0", "source": "local",
                  "dependencies": [0], "root": true },
            ]})
        );
    }

    #[test]
    fn every_platform_gets_an_object_with_both_sections() {
        for p in PLATFORMS {
            let bytes = object_file(p, &graph(), &[("GimbalPlant", "{g}")]).unwrap();
            let file = object::File::parse(&bytes[..]).unwrap();
            let section = |name: &str| {
                let s = file
                    .section_by_name(name)
                    .unwrap_or_else(|| panic!("{}: {name}", p.tuple));
                s.data().unwrap().to_vec()
            };
            let mut json = Vec::new();
            flate2::read::ZlibDecoder::new(&section(DEP_SECTION)[..])
                .read_to_end(&mut json)
                .unwrap();
            let json: serde_json::Value = serde_json::from_slice(&json).unwrap();
            assert_eq!(json, dependency_json(&graph()), "{}", p.tuple);
            assert_eq!(section(ID_SECTION), b"GimbalPlant {g}\n", "{}", p.tuple);
        }
    }

    #[test]
    fn the_keep_arguments_name_the_symbols_as_each_linker_sees_them() {
        let mac = named("aarch64-darwin")[0];
        assert_eq!(
            keep_arguments(mac, true)[..2],
            ["-u".to_owned(), "_AUDITABLE_VERSION_INFO".to_owned()]
        );
        let linux = named("x86_64-linux")[0];
        assert_eq!(
            keep_arguments(linux, false),
            [
                "-Wl,--undefined=AUDITABLE_VERSION_INFO",
                "-Wl,--undefined=GIMBAL_FMI_IDS"
            ]
        );
    }

    use std::io::Read;
}
