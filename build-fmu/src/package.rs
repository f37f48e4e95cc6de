//! Writing the archives: one `.fmu` per variant and standard (FMI 2.0 section 2.3, FMI 3.0
//! section 2.5: `modelDescription.xml`, `binaries/<folder>/<id>.<ext>`, `documentation/`), and
//! the SSP of the loop. Every archive is reproducible (fixed timestamps and permissions) and
//! written through a temporary file, so a failure leaves nothing broken.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::Path;

use gimbal_fmu::VariantEntry;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::licenses::Document;
use crate::macho;
use crate::platform::Platform;
use crate::ssp;
use crate::standard::Standard;

/// One platform's library of one standard, as built.
pub struct Library {
    pub platform: &'static Platform,
    pub bytes: Vec<u8>,
}

/// `binaries/<folder>/` and the library file it holds (without the model identifier).
pub struct Binary {
    pub folder: &'static str,
    pub extension: &'static str,
    pub bytes: Vec<u8>,
    /// The platforms whose libraries it holds (darwin64: both macOS CPUs).
    pub platforms: Vec<&'static Platform>,
}

impl Binary {
    /// Its path in the FMU of `model_identifier`.
    pub fn path(&self, model_identifier: &str) -> String {
        format!(
            "binaries/{}/{model_identifier}.{}",
            self.folder, self.extension
        )
    }
}

/// The binaries of `standard`'s FMUs: one per folder. Platforms that share an FMI 2.0
/// folder are merged into one file (darwin64: a universal Mach-O of both CPUs).
pub fn binaries(standard: Standard, libraries: &[Library]) -> Result<Vec<Binary>, String> {
    let mut binaries: Vec<(Binary, Vec<&[u8]>)> = Vec::new();
    for library in libraries {
        let folder = standard.folder(library.platform);
        match binaries.iter_mut().find(|(b, _)| b.folder == folder) {
            Some((b, slices)) => {
                b.platforms.push(library.platform);
                slices.push(&library.bytes);
            }
            None => binaries.push((
                Binary {
                    folder,
                    extension: library.platform.extension(),
                    bytes: Vec::new(),
                    platforms: vec![library.platform],
                },
                vec![&library.bytes],
            )),
        }
    }
    binaries
        .into_iter()
        .map(|(mut binary, slices)| {
            binary.bytes = match slices[..] {
                [one] => one.to_vec(),
                _ if binary.extension == "dylib" => macho::universal(&slices)?,
                _ => {
                    return Err(format!(
                        "binaries/{}/ would hold {} libraries and build-fmu knows no way to \
                         merge them",
                        binary.folder,
                        slices.len()
                    ))
                }
            };
            Ok(binary)
        })
        .collect()
}

/// The FMU of `entry` and `standard` with `binaries`, its `sbom` and its `licenses`.
pub fn write_fmu(
    path: &Path,
    entry: &VariantEntry,
    standard: Standard,
    binaries: &[Binary],
    sbom: &str,
    licenses: &[Document],
) -> io::Result<()> {
    let id = entry.model_identifier;
    let (xml, html) = (
        standard.model_description(entry),
        (entry.documentation_html)(),
    );
    let mut files: Vec<(String, &[u8])> = vec![("modelDescription.xml".into(), xml.as_bytes())];
    for binary in binaries {
        files.push((binary.path(id), &binary.bytes));
    }
    files.push(("documentation/index.html".into(), html.as_bytes()));
    files.push((crate::sbom::PATH.into(), sbom.as_bytes()));
    for (name, bytes) in licenses {
        files.push((format!("documentation/licenses/{name}"), bytes));
    }
    write_zip(path, files)
}

/// `GimbalSystem.ssp`: SystemStructure.ssd and its aircraft variant, OspSystemStructure.xml,
/// the FMUs and their parameter sets under resources/.
pub fn write_ssp(path: &Path, components: &[ssp::Component], fmus: &[Vec<u8>]) -> io::Result<()> {
    let systems: Vec<(&str, String)> = ssp::Boundary::ALL
        .iter()
        .map(|&b| (b.file(), ssp::system_structure(components, b)))
        .collect();
    let osp = ssp::osp_system_structure(components);
    let parameters: Vec<String> = components.iter().map(ssp::parameter_values).collect();
    let aircraft = ssp::aircraft_parameter_values();
    let mut files: Vec<(String, &[u8])> = systems
        .iter()
        .map(|(file, ssd)| (file.to_string(), ssd.as_bytes()))
        .collect();
    files.push(("OspSystemStructure.xml".into(), osp.as_bytes()));
    for ((c, fmu), values) in components.iter().zip(fmus).zip(&parameters) {
        files.push((c.source(), fmu));
        files.push((c.parameter_file(), values.as_bytes()));
    }
    files.push((ssp::aircraft_parameter_file(), aircraft.as_bytes()));
    write_zip(path, files)
}

fn write_zip(path: &Path, files: Vec<(String, &[u8])>) -> io::Result<()> {
    let mut zip = ZipWriter::new(File::create(path)?);
    for (name, data) in files {
        zip.start_file(name, zip_options())?;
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

/// Write `final_path` through a temporary file beside it, so a failure leaves nothing broken.
pub fn write_atomically(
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

/// Write `bytes` to `path`, creating its folder, unless it holds them already (so cargo, which
/// links `path`, sees it unchanged).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), String> {
    if fs::read(path).is_ok_and(|old| old == bytes) {
        return Ok(());
    }
    let written = path
        .parent()
        .map_or(Ok(()), fs::create_dir_all)
        .and_then(|()| fs::write(path, bytes));
    written.map_err(|e| format!("cannot write {}: {e}", path.display()))
}

pub fn read_library(path: &Path) -> Result<Vec<u8>, String> {
    fs::read(path).map_err(|e| {
        format!(
            "cannot read the built library {}: {e}. Did cargo build it somewhere else?",
            path.display()
        )
    })
}

/// The newest `GLIBC_x.y` symbol version an ELF library names (its version needs sit in
/// `.dynstr`), i.e. the oldest glibc it loads with.
pub fn glibc_needed(elf: &[u8]) -> Option<(u32, u32)> {
    const TAG: &[u8] = b"GLIBC_";
    let mut newest = None;
    for i in 0..elf.len().saturating_sub(TAG.len()) {
        if &elf[i..i + TAG.len()] != TAG {
            continue;
        }
        let rest = &elf[i + TAG.len()..];
        let digits = |s: &[u8]| s.iter().take_while(|b| b.is_ascii_digit()).count();
        let major_len = digits(rest);
        if major_len == 0 || rest.get(major_len) != Some(&b'.') {
            continue;
        }
        let minor_len = digits(&rest[major_len + 1..]);
        let number = |s: &[u8]| std::str::from_utf8(s).ok()?.parse::<u32>().ok();
        if let (Some(major), Some(minor)) = (
            number(&rest[..major_len]),
            number(&rest[major_len + 1..major_len + 1 + minor_len]),
        ) {
            newest = newest.max(Some((major, minor)));
        }
    }
    newest
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platform::named;

    #[test]
    fn one_binary_per_folder() {
        let lib = |name: &str| Library {
            platform: named(name)[0],
            bytes: name.as_bytes().to_vec(),
        };
        let libraries = [lib("x86_64-linux"), lib("aarch64-linux"), lib("win64")];
        let fmi2 = binaries(Standard::Fmi2, &libraries).unwrap();
        let folders: Vec<&str> = fmi2.iter().map(|b| b.folder).collect();
        assert_eq!(folders, ["linux64", "aarch64-linux", "win64"]);
        assert_eq!(fmi2[2].extension, "dll");
        let fmi3 = binaries(Standard::Fmi3, &libraries).unwrap();
        assert_eq!(fmi3[0].folder, "x86_64-linux");
        assert_eq!(fmi3[1].bytes, b"aarch64-linux");
    }

    #[test]
    fn glibc_needed_reads_the_newest_version() {
        let dynstr = b"\0libc.so.6\0GLIBC_2.2.5\0GLIBC_2.17\0GLIBC_2.3\0GLIBC_PRIVATE\0";
        assert_eq!(glibc_needed(dynstr), Some((2, 17)));
        assert_eq!(glibc_needed(b"no versions"), None);
    }
}
