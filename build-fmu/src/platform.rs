//! The platforms an FMU carries a library for, as data: one row per FMI 3.0 platform tuple
//! (FMI 3.0 section 2.5.1.4), with its FMI 2.0 folder, the Rust target that builds it, how it
//! is linked and how the test suite checks it. Adding a platform is one row here plus, for a
//! new kind of linker, its lookup in [`crate::cargo`].

use std::env;

/// One platform.
#[derive(Debug, PartialEq)]
pub struct Platform {
    /// `binaries/<tuple>/` in an FMI 3.0 FMU, e.g. `x86_64-linux`.
    pub tuple: &'static str,
    /// `binaries/<folder>/` in an FMI 2.0 FMU. FMI 2.0.4 section 2.3 standardizes win32/win64,
    /// linux32/linux64 and darwin32/darwin64 and lets vendors introduce further names: ARM Linux
    /// takes its FMI 3.0 tuple, never `linux64`, which importers read as x86_64. Several
    /// platforms may share a folder (darwin64: one universal Mach-O of both CPUs).
    pub fmi2_folder: &'static str,
    /// The Rust target triple.
    pub rust_target: &'static str,
    pub linker: Linker,
    /// How tests/ checks the library, as `--help` and the README's platform table say.
    pub checked: &'static str,
}

/// How the library of a platform is linked.
#[derive(Debug, PartialEq)]
pub enum Linker {
    /// Linux: zig through cargo-zigbuild, against an old glibc (the `--glibc` baseline) so the
    /// library loads on older distributions; without zig, this C compiler (the build
    /// machine's own glibc, or its cross sysroot's).
    Glibc { c_compiler: &'static str },
    /// Windows: the MinGW-w64 C compiler; the library needs only DLLs every Windows has.
    Mingw { c_compiler: &'static str },
    /// macOS: LLD's Mach-O linker (ld64.lld), against build-fmu's own libSystem stub (no Apple
    /// SDK), for macOS `minimum` and newer.
    MachO { minimum: &'static str },
}

/// Every platform build-fmu builds, in the order the FMUs list them.
pub const PLATFORMS: &[Platform] = &[
    Platform {
        tuple: "x86_64-linux",
        fmi2_folder: "linux64",
        rust_target: "x86_64-unknown-linux-gnu",
        linker: Linker::Glibc { c_compiler: "cc" },
        checked: "run natively (the whole test suite)",
    },
    Platform {
        tuple: "aarch64-linux",
        fmi2_folder: "aarch64-linux",
        rust_target: "aarch64-unknown-linux-gnu",
        linker: Linker::Glibc {
            c_compiler: "aarch64-linux-gnu-gcc",
        },
        checked: "run under qemu-aarch64 by the scripted C master, against x86_64-linux",
    },
    Platform {
        tuple: "x86_64-windows",
        fmi2_folder: "win64",
        rust_target: "x86_64-pc-windows-gnu",
        linker: Linker::Mingw {
            c_compiler: "x86_64-w64-mingw32-gcc",
        },
        checked: "run under Wine by the scripted C master, against x86_64-linux",
    },
    Platform {
        tuple: "x86_64-darwin",
        fmi2_folder: "darwin64",
        rust_target: "x86_64-apple-darwin",
        linker: Linker::MachO { minimum: "10.12" },
        checked: "static checks with LLVM's Mach-O tools (not run: no Mac here)",
    },
    Platform {
        tuple: "aarch64-darwin",
        fmi2_folder: "darwin64",
        rust_target: "aarch64-apple-darwin",
        linker: Linker::MachO { minimum: "11.0" },
        checked: "static checks with LLVM's Mach-O tools, code signature (not run: no Mac here)",
    },
];

impl Platform {
    /// `linux`, `windows` or `darwin`: the second part of the tuple.
    pub fn os(&self) -> &'static str {
        self.tuple.split_once('-').map_or(self.tuple, |(_, os)| os)
    }

    /// The file extension of a shared library on this platform (FMI 2.0 section 2.3).
    pub fn extension(&self) -> &'static str {
        match self.os() {
            "windows" => "dll",
            "darwin" => "dylib",
            _ => "so",
        }
    }

    /// The file name cargo gives the cdylib `lib_name` on this platform.
    pub fn library_file(&self, lib_name: &str) -> String {
        let prefix = if self.os() == "windows" { "" } else { "lib" };
        format!("{prefix}{lib_name}.{}", self.extension())
    }
}

/// The platforms a `--platforms` name means: an FMI 3.0 tuple, or an FMI 2.0 folder (darwin64:
/// both macOS CPUs). Empty when the name is neither.
pub fn named(name: &str) -> Vec<&'static Platform> {
    PLATFORMS
        .iter()
        .filter(|p| p.tuple == name || p.fmi2_folder == name)
        .collect()
}

/// Every name `--platforms` accepts, for messages: the tuples, then the FMI 2.0 folders that
/// differ from them.
pub fn names() -> Vec<&'static str> {
    let mut names: Vec<&str> = PLATFORMS.iter().map(|p| p.tuple).collect();
    for p in PLATFORMS {
        if !names.contains(&p.fmi2_folder) {
            names.push(p.fmi2_folder);
        }
    }
    names
}

/// This machine's platform, if it is one of the table's.
pub fn host() -> Option<&'static Platform> {
    let os = match env::consts::OS {
        "macos" => "darwin",
        os => os,
    };
    let tuple = format!("{}-{os}", env::consts::ARCH);
    PLATFORMS.iter().find(|p| p.tuple == tuple)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_keyed_by_the_fmi3_tuple() {
        for (i, p) in PLATFORMS.iter().enumerate() {
            assert!(
                PLATFORMS[..i].iter().all(|q| q.tuple != p.tuple),
                "{}",
                p.tuple
            );
            let arch = p.tuple.split('-').next().unwrap();
            assert!(
                p.rust_target.starts_with(arch),
                "{}: {}",
                p.tuple,
                p.rust_target
            );
        }
        // FMI 2.0 `linux64` is x86_64 only: an ARM library must never go there.
        let arm = named("aarch64-linux");
        assert_eq!(arm.len(), 1);
        assert_ne!(arm[0].fmi2_folder, "linux64");
    }

    #[test]
    fn names_and_library_files() {
        assert_eq!(named("linux64")[0].tuple, "x86_64-linux");
        assert_eq!(named("win64")[0].tuple, "x86_64-windows");
        let mac: Vec<&str> = named("darwin64").iter().map(|p| p.tuple).collect();
        assert_eq!(mac, ["x86_64-darwin", "aarch64-darwin"]);
        assert!(named("win32").is_empty());
        assert!(names().contains(&"darwin64") && names().contains(&"aarch64-darwin"));
        let file = |t: &str| named(t)[0].library_file("gimbal_fmi2");
        assert_eq!(file("x86_64-linux"), "libgimbal_fmi2.so");
        assert_eq!(file("x86_64-windows"), "gimbal_fmi2.dll");
        assert_eq!(file("aarch64-darwin"), "libgimbal_fmi2.dylib");
    }
}
