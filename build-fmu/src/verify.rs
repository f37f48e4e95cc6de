//! `build-fmu verify FILE.fmu...`: checks an FMU against what it says about itself, reading
//! its files and never running its code. One line per check, `ok` or `FAIL` and what differs:
//!
//! - `modelDescription.xml` hashes to its own GUID / instantiationToken (build-fmu derives it
//!   from the XML, so an edited description no longer matches it);
//! - `documentation/sbom.cdx.json` is CycloneDX 1.6 and its root is this FMU (model
//!   identifier, version, GUID / token, FMI version);
//! - every binary the SBOM names is in the FMU with the SBOM's SHA-256, and every binary of the
//!   FMU is in the SBOM;
//! - each binary is where its platform's folder says (`binaries/<folder>/<id>.<ext>`), of the
//!   format and CPU(s) of that folder, for the platforms the SBOM gives it;
//! - it exports the standard's functions only (`fmi2*` or `fmi3*`), the same in every binary;
//! - its `.fmi-id` section names this FMU's GUID / token, and its `.dep-v0` dependency list
//!   (cargo-auditable's) is the crates the SBOM says it links, at the same versions (the
//!   slices of a universal file: each a part of them, together all of them).

use std::collections::{BTreeMap, BTreeSet};
use std::io::{Cursor, Read};
use std::path::Path;

use gimbal_fmu::xml::{elements, guid_of};
use object::read::macho::{FatArch, MachOFatFile32};
use object::{Architecture, BinaryFormat, Object, ObjectSection};
use serde_json::Value;

use crate::auditable::{self, DEP_SECTION, ID_SECTION};
use crate::platform::{Platform, PLATFORMS};
use crate::sbom::{self, sha256};
use crate::standard::Standard;

/// The outcome of the checks of one or more FMUs: their lines, and whether one failed.
#[derive(Default)]
pub struct Report {
    pub lines: Vec<String>,
    pub failed: bool,
}

impl Report {
    fn check(&mut self, fmu: &str, what: &str, result: Result<String, String>) -> bool {
        let ok = result.is_ok();
        let (mark, detail) = match result {
            Ok(detail) => ("ok  ", detail),
            Err(detail) => ("FAIL", detail),
        };
        let detail = if detail.is_empty() {
            String::new()
        } else {
            format!(": {detail}")
        };
        self.lines.push(format!("{mark} {fmu}: {what}{detail}"));
        self.failed |= !ok;
        ok
    }
}

/// The files of an FMU, by path.
type Files = BTreeMap<String, Vec<u8>>;

fn unzip(bytes: &[u8]) -> Result<Files, String> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| e.to_string())?;
    let mut files = Files::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| e.to_string())?;
        let name = entry.name().map_err(|e| e.to_string())?.into_owned();
        let mut data = Vec::new();
        entry
            .read_to_end(&mut data)
            .map_err(|e| format!("{name}: {e}"))?;
        files.insert(name, data);
    }
    Ok(files)
}

/// What modelDescription.xml says: the FMI version, the GUID / token, the version, and the
/// model identifiers of its interface types.
struct Description {
    standard: Standard,
    identity: String,
    version: String,
    model_identifiers: BTreeSet<String>,
}

fn describe(xml: &str) -> Result<Description, String> {
    let mut root: Option<BTreeMap<String, String>> = None;
    let mut model_identifiers = BTreeSet::new();
    for (name, attributes) in elements(xml)? {
        let attributes: BTreeMap<String, String> = attributes.into_iter().collect();
        match name.as_str() {
            "fmiModelDescription" => root = Some(attributes),
            "CoSimulation" | "ModelExchange" | "ScheduledExecution" => {
                model_identifiers.extend(attributes.get("modelIdentifier").cloned());
            }
            _ => {}
        }
    }
    let root = root.ok_or("no fmiModelDescription element")?;
    let standard = match root.get("fmiVersion").map(String::as_str) {
        Some("2.0") => Standard::Fmi2,
        Some(v) if v.starts_with("3.") => Standard::Fmi3,
        other => return Err(format!("fmiVersion {other:?} is neither 2.0 nor 3.x")),
    };
    let attribute = |name: &str| {
        root.get(name)
            .cloned()
            .ok_or_else(|| format!("fmiModelDescription has no {name}"))
    };
    Ok(Description {
        identity: attribute(standard.identity_name())?,
        version: attribute("version")?,
        standard,
        model_identifiers,
    })
}

/// The GUID / token the description hashes to: build-fmu hashes it with the attribute empty.
fn own_identity(xml: &str, d: &Description) -> String {
    let name = d.standard.identity_name();
    guid_of(&xml.replacen(
        &format!(" {name}=\"{}\"", d.identity),
        &format!(" {name}=\"\""),
        1,
    ))
}

/// The value of the SBOM component's property `name` (every one, in order).
fn properties<'a>(component: &'a Value, name: &str) -> Vec<&'a str> {
    component["properties"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|p| p["name"] == name)
        .filter_map(|p| p["value"].as_str())
        .collect()
}

fn sbom_sha256(component: &Value) -> Option<&str> {
    component["hashes"]
        .as_array()?
        .iter()
        .find(|h| h["alg"] == "SHA-256")?["content"]
        .as_str()
}

/// One library (a slice of a universal Mach-O file is one too): its format, CPU, exports and
/// the sections of [`auditable`].
struct Library {
    format: BinaryFormat,
    architecture: Architecture,
    exports: BTreeSet<String>,
    ids: Option<Vec<u8>>,
    dependencies: Option<Vec<u8>>,
}

fn read_library(bytes: &[u8]) -> Result<Library, String> {
    let file = object::File::parse(bytes).map_err(|e| format!("not a library: {e}"))?;
    let mut exports = BTreeSet::new();
    for export in file
        .exports()
        .map_err(|e| format!("unreadable exports: {e}"))?
    {
        let export = export.map_err(|e| format!("an unreadable export: {e}"))?;
        let name = match export.name() {
            object::read::NameOrOrdinal::Name(name) => String::from_utf8_lossy(name),
            object::read::NameOrOrdinal::Ordinal(n) => format!("(ordinal {n})").into(),
        };
        // Mach-O prefixes C names with an underscore.
        let name = match file.format() {
            BinaryFormat::MachO => name.strip_prefix('_').unwrap_or(&name).to_owned(),
            _ => name.into_owned(),
        };
        exports.insert(name);
    }
    let section = |name: &str| {
        file.section_by_name(name)
            .and_then(|s| s.data().ok())
            .map(<[u8]>::to_vec)
    };
    Ok(Library {
        format: file.format(),
        architecture: file.architecture(),
        exports,
        ids: section(ID_SECTION),
        dependencies: section(DEP_SECTION),
    })
}

/// The libraries in a binary: one, or each slice of a universal Mach-O file.
fn libraries(bytes: &[u8]) -> Result<Vec<Library>, String> {
    match MachOFatFile32::parse(bytes) {
        Ok(fat) => fat
            .arches()
            .iter()
            .map(|a| read_library(a.data(bytes).map_err(|e| e.to_string())?))
            .collect(),
        Err(_) => Ok(vec![read_library(bytes)?]),
    }
}

/// The format of a platform's libraries: its object files' ([`auditable::format`]), linked
/// (a Windows DLL is PE, its objects COFF).
fn library_format(platform: &Platform) -> BinaryFormat {
    match auditable::format(platform) {
        BinaryFormat::Coff => BinaryFormat::Pe,
        format => format,
    }
}

/// The crates (name, version) a `.dep-v0` section lists.
fn listed_crates(section: &[u8]) -> Result<BTreeSet<(String, String)>, String> {
    let mut json = Vec::new();
    flate2::read::ZlibDecoder::new(section)
        .read_to_end(&mut json)
        .map_err(|e| format!("{DEP_SECTION} is not zlib data: {e}"))?;
    let list: Value =
        serde_json::from_slice(&json).map_err(|e| format!("{DEP_SECTION} is not JSON: {e}"))?;
    Ok(list["packages"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| {
            let text = |k: &str| p[k].as_str().unwrap_or_default().to_owned();
            (text("name"), text("version"))
        })
        .collect())
}

/// The crates (name, version) the SBOM says `file` links: the crates it depends on, apart from
/// the standard library (which `.dep-v0` does not list).
fn sbom_crates(sbom: &Value, file: &str) -> BTreeSet<(String, String)> {
    let components: BTreeMap<&str, &Value> = sbom["components"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|c| Some((c["bom-ref"].as_str()?, c)))
        .collect();
    sbom["dependencies"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|d| d["ref"] == file)
        .filter_map(|d| d["dependsOn"].as_array())
        .flatten()
        .filter_map(Value::as_str)
        .filter(|r| !r.starts_with(sbom::STD_REF_PREFIX))
        .filter_map(|r| components.get(r))
        .map(|c| {
            let text = |k: &str| c[k].as_str().unwrap_or_default().to_owned();
            (text("name"), text("version"))
        })
        .collect()
}

/// What differs between two sets of crates, for a message.
fn difference(listed: &BTreeSet<(String, String)>, sbom: &BTreeSet<(String, String)>) -> String {
    let show = |set: BTreeSet<&(String, String)>| {
        set.iter()
            .map(|(n, v)| format!("{n} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "its {DEP_SECTION} lists [{}] that the SBOM does not, the SBOM [{}] that its \
         {DEP_SECTION} does not",
        show(listed.difference(sbom).collect()),
        show(sbom.difference(listed).collect())
    )
}

/// The platforms of `standard` whose binaries go to `binaries/<folder>/`.
fn platforms_of(standard: Standard, folder: &str) -> Vec<&'static Platform> {
    PLATFORMS
        .iter()
        .filter(|p| standard.folder(p) == folder)
        .collect()
}

/// Checks the FMU at `path`, adding its lines to `report`.
pub fn verify(path: &Path, report: &mut Report) {
    // As given: two FMUs of one name (FMI 2.0 and 3.0) stay apart.
    let name = path.display().to_string();
    let files = std::fs::read(path)
        .map_err(|e| format!("cannot read it: {e}"))
        .and_then(|bytes| unzip(&bytes).map_err(|e| format!("not a zip archive: {e}")));
    let Some(files) = report
        .check(
            &name,
            "unzip",
            files
                .as_ref()
                .map(|f| format!("{} files", f.len()))
                .map_err(Clone::clone),
        )
        .then(|| files.ok())
        .flatten()
    else {
        return;
    };
    let xml = files
        .get("modelDescription.xml")
        .map(|b| String::from_utf8_lossy(b).into_owned())
        .ok_or_else(|| "no modelDescription.xml at the archive's root".to_owned());
    let description = xml.as_ref().map_err(Clone::clone).and_then(|x| describe(x));
    let (Ok(xml), Ok(d)) = (&xml, &description) else {
        report.check(
            &name,
            "modelDescription.xml",
            description.map(|_| String::new()),
        );
        return;
    };
    let what = format!(
        "modelDescription.xml hashes to its {}",
        d.standard.identity_name()
    );
    let own = own_identity(xml, d);
    report.check(
        &name,
        &what,
        if own == d.identity {
            Ok(d.identity.clone())
        } else {
            Err(format!(
                "it says {}, its content hashes to {own}: the description was changed after \
                 build-fmu wrote it",
                d.identity
            ))
        },
    );
    let id = match d.model_identifiers.iter().collect::<Vec<_>>()[..] {
        [one] => one.clone(),
        ref ids => {
            report.check(
                &name,
                "one modelIdentifier",
                Err(format!("the interface types name {ids:?}")),
            );
            return;
        }
    };
    let sbom: Result<Value, String> = files
        .get(sbom::PATH)
        .ok_or_else(|| format!("no {}", sbom::PATH))
        .and_then(|b| {
            serde_json::from_slice(b).map_err(|e| format!("{} is not JSON: {e}", sbom::PATH))
        })
        .and_then(|v: Value| {
            if v["bomFormat"] == "CycloneDX" && v["specVersion"] == "1.6" {
                Ok(v)
            } else {
                Err("not a CycloneDX 1.6 document".to_owned())
            }
        });
    let Some(sbom) = report
        .check(
            &name,
            sbom::PATH,
            sbom.as_ref()
                .map(|_| "CycloneDX 1.6".into())
                .map_err(Clone::clone),
        )
        .then(|| sbom.ok())
        .flatten()
    else {
        return;
    };
    let root = &sbom["metadata"]["component"];
    let identity_property = format!("fmi:{}", d.standard.identity_name());
    let said = [
        ("name", root["name"].as_str(), id.as_str()),
        ("version", root["version"].as_str(), d.version.as_str()),
        (
            "fmi:version",
            properties(root, "fmi:version").first().copied(),
            d.standard.version(),
        ),
        (
            identity_property.as_str(),
            properties(root, &identity_property).first().copied(),
            d.identity.as_str(),
        ),
    ];
    for (field, sbom_value, description_value) in said {
        report.check(
            &name,
            &format!("the SBOM's FMU {field} is the modelDescription's"),
            if sbom_value == Some(description_value) {
                Ok(description_value.to_owned())
            } else {
                Err(format!(
                    "the SBOM says {sbom_value:?}, modelDescription.xml {description_value:?}"
                ))
            },
        );
    }
    let sbom_files: BTreeMap<&str, &Value> = sbom["components"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|c| c["type"] == "file")
        .filter_map(|c| Some((c["name"].as_str()?, c)))
        .collect();
    for (path, component) in &sbom_files {
        let result = match (files.get(*path), sbom_sha256(component)) {
            (None, _) => Err("the SBOM names it, the FMU does not have it".to_owned()),
            (Some(_), None) => Err("the SBOM gives it no SHA-256".to_owned()),
            (Some(bytes), Some(want)) if sha256(bytes) == want => Ok(format!("SHA-256 {want}")),
            (Some(bytes), Some(want)) => Err(format!(
                "SHA-256 {} where the SBOM says {want}",
                sha256(bytes)
            )),
        };
        report.check(&name, path, result);
    }
    let mut exports: Option<BTreeSet<String>> = None;
    for (path, bytes) in files
        .iter()
        .filter(|(p, _)| p.starts_with("binaries/") && !p.ends_with('/'))
    {
        if !sbom_files.contains_key(path.as_str()) {
            report.check(&name, path, Err("in the FMU, but not in the SBOM".into()));
            continue;
        }
        let claimed = properties(sbom_files[path.as_str()], "fmi:platform");
        let result = check_binary(path, bytes, &id, d, &claimed, &sbom, &mut exports);
        report.check(
            &name,
            &format!("{path} is what its folder and the SBOM say"),
            result,
        );
    }
}

/// The checks of one binary at `path` of the FMU: its folder's platforms (which the SBOM must
/// claim), their format and CPU, the exports (the same as the binaries before: `exports`), the
/// sections.
fn check_binary(
    path: &str,
    bytes: &[u8],
    id: &str,
    d: &Description,
    claimed: &[&str],
    sbom: &Value,
    exports: &mut Option<BTreeSet<String>>,
) -> Result<String, String> {
    let parts: Vec<&str> = path.split('/').collect();
    let [_, folder, file] = parts[..] else {
        return Err("not binaries/<platform>/<file>".into());
    };
    let platforms = platforms_of(d.standard, folder);
    let Some(first) = platforms.first() else {
        return Err(format!(
            "binaries/{folder}/ is no platform of FMI {}",
            d.standard.version()
        ));
    };
    let expected_file = format!("{id}.{}", first.extension());
    if file != expected_file {
        return Err(format!(
            "the library of {id} is {expected_file}, not {file}"
        ));
    }
    let tuples: Vec<&str> = platforms.iter().map(|p| p.tuple).collect();
    if claimed != tuples {
        return Err(format!(
            "the SBOM claims platforms {claimed:?}, binaries/{folder}/ holds {tuples:?}"
        ));
    }
    let libraries = libraries(bytes)?;
    if libraries.len() != platforms.len() {
        return Err(format!(
            "{} libraries in the file, {} platforms for binaries/{folder}/",
            libraries.len(),
            platforms.len()
        ));
    }
    let prefix = match d.standard {
        Standard::Fmi2 => "fmi2",
        Standard::Fmi3 => "fmi3",
    };
    let want_crates = sbom_crates(sbom, &sbom::file_ref(path));
    let mut all_listed = BTreeSet::new();
    for (platform, library) in platforms.iter().zip(&libraries) {
        let (format, cpu) = (library_format(platform), auditable::architecture(platform)?);
        if (library.format, library.architecture) != (format, cpu) {
            return Err(format!(
                "{}: a {:?} {:?} library, not {format:?} {cpu:?}",
                platform.tuple, library.format, library.architecture
            ));
        }
        let foreign: Vec<&String> = library
            .exports
            .iter()
            .filter(|e| !e.starts_with(prefix))
            .collect();
        if library.exports.is_empty() || !foreign.is_empty() {
            return Err(format!(
                "{}: exports {} functions, of which not {prefix}*: {foreign:?}",
                platform.tuple,
                library.exports.len()
            ));
        }
        match exports {
            Some(before) if *before != library.exports => {
                let differ: Vec<&String> = before.symmetric_difference(&library.exports).collect();
                return Err(format!(
                    "{}: exports other functions than the binaries before: {differ:?}",
                    platform.tuple
                ));
            }
            Some(_) => {}
            None => *exports = Some(library.exports.clone()),
        }
        let line = format!("{id} {}", d.identity);
        let ids = library.ids.as_deref().map(String::from_utf8_lossy);
        match ids {
            None => {
                return Err(format!(
                    "{}: no {ID_SECTION} section (not built by this build-fmu?)",
                    platform.tuple
                ))
            }
            Some(ids) if !ids.lines().any(|l| l == line) => {
                return Err(format!(
                    "{}: its {ID_SECTION} section names [{}], not {id} {}",
                    platform.tuple,
                    ids.lines().collect::<Vec<_>>().join("; "),
                    d.identity
                ))
            }
            Some(_) => {}
        }
        let listed = listed_crates(
            library
                .dependencies
                .as_deref()
                .ok_or_else(|| format!("{}: no {DEP_SECTION} section", platform.tuple))?,
        )?;
        if !listed.is_subset(&want_crates) {
            return Err(format!(
                "{}: {}",
                platform.tuple,
                difference(&listed, &want_crates)
            ));
        }
        all_listed.extend(listed);
    }
    // A universal file's slices may link different crates (cfg-dependent dependencies); the
    // SBOM names the union, each slice a part of it.
    if all_listed != want_crates {
        return Err(format!(
            "{folder}: {}",
            difference(&all_listed, &want_crates)
        ));
    }
    Ok(format!(
        "{} {prefix}* functions, {} crates in {DEP_SECTION}, {} named in {ID_SECTION}",
        exports.as_ref().map_or(0, BTreeSet::len),
        want_crates.len(),
        d.identity
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_fmu::variants::VARIANTS;

    #[test]
    fn a_description_as_written_hashes_to_its_identity_and_an_edited_one_does_not() {
        for entry in VARIANTS {
            for standard in Standard::ALL {
                let xml = standard.model_description(entry);
                let d = describe(&xml).unwrap();
                assert_eq!(d.identity, standard.identity(entry));
                assert_eq!(d.model_identifiers.len(), 1);
                assert_eq!(
                    own_identity(&xml, &d),
                    d.identity,
                    "{}",
                    entry.model_identifier
                );
                let edited = xml.replacen("causality=\"parameter\"", "causality=\"input\"", 1);
                assert_ne!(own_identity(&edited, &d), d.identity);
            }
        }
    }

    #[test]
    fn the_folders_platforms() {
        let tuples = |s, f| {
            platforms_of(s, f)
                .iter()
                .map(|p| p.tuple)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            tuples(Standard::Fmi2, "darwin64"),
            ["x86_64-darwin", "aarch64-darwin"]
        );
        assert_eq!(tuples(Standard::Fmi3, "x86_64-windows"), ["x86_64-windows"]);
        assert!(tuples(Standard::Fmi2, "x86_64-linux").is_empty());
    }

    #[test]
    fn a_file_that_is_no_zip_fails_at_the_first_check() {
        let path = std::env::temp_dir().join(format!("gimbal-junk-{}.fmu", std::process::id()));
        std::fs::write(&path, b"junk").unwrap();
        let mut report = Report::default();
        verify(&path, &mut report);
        std::fs::remove_file(&path).unwrap();
        assert!(report.failed);
        assert_eq!(report.lines.len(), 1, "{:?}", report.lines);
        assert!(
            report.lines[0].contains("not a zip archive"),
            "{:?}",
            report.lines
        );
    }
}
