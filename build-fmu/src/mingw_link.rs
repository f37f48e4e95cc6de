//! The win64 link, through a command line that does not name the target directory.
//!
//! GNU ld lays out a DLL's import tables (the `.idata$*` sections) in the order of its input
//! files' names as the command line gives them (its PE linker script sorts them, `SORT(*)`).
//! rustc names its inputs by absolute paths in the target directory (the raw-dylib imports of
//! std sit in a copy of std's rlib there), the MinGW import libraries by paths under `/usr`: so
//! the DLL's bytes would depend on whether the target directory's path sorts before `/usr`
//! (`/home/…`, `/tmp/…`) or after it (`/var/tmp/…`, `/work/…`).
//!
//! build-fmu therefore names itself as the win64 linker ([`link_through_build_fmu`]). Run by rustc, it
//! rewrites every argument that points into the target directory relative to the directory of
//! the output (`-o`), runs the MinGW C compiler there, and the input order, hence the bytes, no
//! longer depend on where the target directory is.

use std::env;
use std::ffi::OsString;
use std::path::{Component, Path, PathBuf};
use std::process::{Command, ExitCode};

/// The C compiler the link runs (set for rustc by [`link_through_build_fmu`]).
const CC_VAR: &str = "GIMBAL_FMU_MINGW_CC";
/// The target directory whose paths the link names relatively.
const TARGET_DIR_VAR: &str = "GIMBAL_FMU_MINGW_TARGET_DIR";

/// Makes `command` (a cargo build) link through build-fmu: `linker_var` (cargo's
/// `CARGO_TARGET_<TRIPLE>_LINKER`) names this executable, which then runs `cc`. Where this
/// executable's path is unknown, `cc` links directly and the bytes depend on the target
/// directory's path (said on stderr).
pub fn link_through_build_fmu(
    command: &mut Command,
    linker_var: &str,
    cc: &str,
    target_dir: &Path,
) {
    match env::current_exe() {
        Ok(exe) => {
            command
                .env(linker_var, exe)
                .env(CC_VAR, cc)
                .env(TARGET_DIR_VAR, target_dir);
        }
        Err(e) => {
            eprintln!(
                "build-fmu: warning: this executable's path is unknown ({e}): {cc} links the \
                 win64 library directly, and its bytes depend on the target directory's path"
            );
            command.env(linker_var, cc);
        }
    }
}

/// When rustc runs build-fmu as its linker, the link's exit status; otherwise `None`.
pub fn run_if_linker() -> Option<ExitCode> {
    let cc = env::var_os(CC_VAR)?;
    let target_dir = PathBuf::from(env::var_os(TARGET_DIR_VAR)?);
    let args: Vec<OsString> = env::args_os().skip(1).collect();
    let (dir, args) = relative_command(&args, &target_dir);
    // rustc falls back to a response file only past the system's command-line limit; its
    // paths are not rewritten, so say what that costs.
    if dir.is_none()
        && args
            .iter()
            .any(|a| a.to_str().is_some_and(|a| a.starts_with('@')))
    {
        eprintln!(
            "build-fmu (linking for win64): warning: rustc passed a response file, whose paths \
             are not made relative: this DLL's import tables may depend on the target \
             directory's path (the bytes are still a working DLL)"
        );
    }
    let mut command = Command::new(&cc);
    command
        .args(&args)
        .env_remove(CC_VAR)
        .env_remove(TARGET_DIR_VAR);
    if let Some(dir) = &dir {
        command.current_dir(dir);
    }
    Some(match command.status() {
        Ok(status) => status
            .code()
            .map_or(ExitCode::FAILURE, |c| ExitCode::from(c.clamp(0, 255) as u8)),
        Err(e) => {
            eprintln!(
                "build-fmu (linking for win64): cannot run the C compiler {}: {e}; install it \
                 (Debian: apt-get install gcc-mingw-w64-x86-64)",
                Path::new(&cc).display()
            );
            ExitCode::FAILURE
        }
    })
}

/// The directory to link in (the output's, when it lies in `target_dir`) and the arguments with
/// every path into `target_dir` relative to it; the arguments unchanged when the output lies
/// elsewhere. A path counts where an argument is one, or follows a `,` or `=` (`-Wl,FILE`,
/// `-Wl,--out-implib=FILE`) or `-L`.
fn relative_command(args: &[OsString], target_dir: &Path) -> (Option<PathBuf>, Vec<OsString>) {
    let output = args
        .iter()
        .position(|a| a == "-o")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from);
    let Some(dir) = output
        .as_deref()
        .and_then(Path::parent)
        .filter(|d| d.starts_with(target_dir))
    else {
        return (None, args.to_vec());
    };
    let (Some(root), Some(dir_str)) = (target_dir.to_str(), dir.to_str()) else {
        return (None, args.to_vec());
    };
    let rewritten = args
        .iter()
        .map(|arg| match arg.to_str() {
            Some(text) => rewrite(text, root, dir_str).into(),
            None => arg.clone(),
        })
        .collect();
    (Some(dir.to_owned()), rewritten)
}

/// `arg` with its path into `root` made relative to `dir` (a directory in `root`).
fn rewrite(arg: &str, root: &str, dir: &str) -> String {
    let start = [0]
        .into_iter()
        .chain(arg.match_indices([',', '=']).map(|(i, _)| i + 1))
        .chain(arg.starts_with("-L").then_some(2))
        .find(|&i| Path::new(&arg[i..]).starts_with(root));
    match start {
        Some(i) => format!(
            "{}{}",
            &arg[..i],
            relative(Path::new(&arg[i..]), Path::new(dir)).display()
        ),
        None => arg.to_owned(),
    }
}

/// `path` relative to `dir`, both absolute and in one tree: `..` for each of `dir`'s components
/// that `path` does not share.
fn relative(path: &Path, dir: &Path) -> PathBuf {
    let common = path
        .components()
        .zip(dir.components())
        .take_while(|(a, b)| a == b)
        .count();
    let ups = dir.components().skip(common).map(|_| Component::ParentDir);
    let mut out: PathBuf = ups.collect();
    out.extend(path.components().skip(common));
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[&str]) -> Vec<OsString> {
        list.iter().map(OsString::from).collect()
    }

    #[test]
    fn paths_into_the_target_dir_become_relative_to_the_output() {
        let root = Path::new("/home/u/t");
        let deps = "/home/u/t/x86_64-pc-windows-gnu/release/deps";
        let (dir, out) = relative_command(
            &args(&[
                &format!("-Wl,{deps}/rustcAb12Cd/list.def"),
                &format!("{deps}/rustcAb12Cd/libstd-5c58.rlib"),
                "/home/u/t/gimbal-fmu-audit/x.o",
                "/usr/lib/gcc/x86_64-w64-mingw32/12-win32/crtend.o",
                "-L/home/u/t/x86_64-pc-windows-gnu/release/deps",
                "-L/usr/x86_64-w64-mingw32/lib",
                "-lkernel32",
                "-o",
                &format!("{deps}/gimbal_fmi2.dll"),
                &format!("-Wl,--out-implib={deps}/libgimbal_fmi2.dll.a"),
                "/home/u/tother/y.o",
            ]),
            root,
        );
        assert_eq!(dir.as_deref(), Some(Path::new(deps)));
        assert_eq!(
            out,
            args(&[
                "-Wl,rustcAb12Cd/list.def",
                "rustcAb12Cd/libstd-5c58.rlib",
                "../../../gimbal-fmu-audit/x.o",
                "/usr/lib/gcc/x86_64-w64-mingw32/12-win32/crtend.o",
                "-L.",
                "-L/usr/x86_64-w64-mingw32/lib",
                "-lkernel32",
                "-o",
                "gimbal_fmi2.dll",
                "-Wl,--out-implib=libgimbal_fmi2.dll.a",
                "/home/u/tother/y.o",
            ])
        );
    }

    #[test]
    fn an_output_outside_the_target_dir_leaves_the_command_alone() {
        let list = args(&["/t/a.o", "-o", "/elsewhere/a.dll"]);
        assert_eq!(
            relative_command(&list, Path::new("/t")),
            (None, list.clone())
        );
        let no_output = args(&["/t/a.o"]);
        assert_eq!(
            relative_command(&no_output, Path::new("/t")),
            (None, no_output.clone())
        );
    }
}
