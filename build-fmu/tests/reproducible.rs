//! The same commit gives the same bytes: two copies of this commit's tree (`git archive HEAD`) in
//! two directories of different lengths, each built by its own build-fmu into its own
//! CARGO_TARGET_DIR with its own cargo home (the second's registry is the first's under another
//! path, so the crates' sources sit at other absolute paths), give byte-identical FMUs and SSP
//! for x86_64-linux and x86_64-windows (whose GNU link would otherwise write its time and
//! rustc's temporary directory into the DLL, and order its import tables by where the target
//! directory is: so one build sits under the temporary directory, `/tmp`, which sorts before
//! `/usr`, the other under `/var/tmp`, which sorts after it); and no binary names a directory
//! of either build (workspace, target directory, cargo home).
//!
//! Long (two release builds of the libraries, the Windows standard library included, and of
//! build-fmu): release only, as in tests/run.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("build-fmu lives in the workspace")
        .to_path_buf()
}

fn run(command: &mut Command) {
    let status = command.status().expect("the command runs");
    assert!(status.success(), "{command:?} failed: {status}");
}

/// This commit's tree, unpacked into `dir`.
fn unpack_head(dir: &Path) {
    fs::create_dir_all(dir).unwrap();
    let archive = Command::new("git")
        .current_dir(root())
        .args(["archive", "--format=tar", "HEAD"])
        .output()
        .expect("git runs");
    assert!(archive.status.success(), "git archive HEAD failed");
    let mut tar = Command::new("tar")
        .current_dir(dir)
        .arg("-x")
        .stdin(std::process::Stdio::piped())
        .spawn()
        .expect("tar runs");
    std::io::Write::write_all(tar.stdin.as_mut().unwrap(), &archive.stdout).unwrap();
    assert!(tar.wait().unwrap().success(), "tar -x failed");
}

/// Cargo's home as cargo finds it.
fn cargo_home() -> PathBuf {
    std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap()).join(".cargo"))
}

/// Another cargo home at `dir` whose registry (and git checkouts) are this one's, by symlink.
fn second_cargo_home(dir: &Path) -> PathBuf {
    fs::create_dir_all(dir).unwrap();
    for name in ["registry", "git"] {
        let source = cargo_home().join(name);
        if source.exists() {
            std::os::unix::fs::symlink(&source, dir.join(name)).unwrap();
        }
    }
    dir.to_path_buf()
}

/// Every file under `dir`, by its path relative to it, sorted.
fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).unwrap().to_path_buf();
                out.push((rel, fs::read(&path).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// The binaries inside the FMU at `fmu`, one after the other.
fn binaries_in(fmu: &Path) -> Vec<u8> {
    let mut zip = zip::ZipArchive::new(fs::File::open(fmu).unwrap()).unwrap();
    let mut bytes = Vec::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).unwrap();
        if entry.name().unwrap().starts_with("binaries/") {
            std::io::Read::read_to_end(&mut entry, &mut bytes).unwrap();
        }
    }
    bytes
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "long: cargo test -p build-fmu --release --test reproducible"
)]
fn the_same_commit_built_twice_elsewhere_gives_the_same_bytes() {
    let name = format!("gimbal-reproducible-{}", std::process::id());
    let scratch = [
        std::env::temp_dir().join(&name),
        Path::new("/var/tmp").join(&name),
    ];
    let before_usr = |p: &Path| p.as_os_str() < "/usr";
    assert!(
        before_usr(&scratch[0]) && !before_usr(&scratch[1]),
        "{} must sort before /usr (and /var/tmp after it) for this test to cover both sides: \
         unset TMPDIR or point it at /tmp",
        scratch[0].display()
    );
    for dir in &scratch {
        let _ = fs::remove_dir_all(dir);
    }
    let builds = [
        (scratch[0].join("a"), cargo_home()),
        (
            scratch[1].join("second-build-in-a-longer-path"),
            second_cargo_home(&scratch[1].join("cargo-home-b")),
        ),
    ];
    let mut outputs = Vec::new();
    for (dir, home) in &builds {
        let (source, target, out) = (dir.join("src"), dir.join("target"), dir.join("fmu"));
        unpack_head(&source);
        run(Command::new(env!("CARGO"))
            .current_dir(&source)
            .env("CARGO_TARGET_DIR", &target)
            .env("CARGO_HOME", home)
            .env("CARGO_NET_OFFLINE", "true")
            .args(["run", "--release", "--locked", "-p", "build-fmu", "--"])
            .args(["--platforms", "x86_64-linux,x86_64-windows", "--out"])
            .arg(&out));
        let written = files(&out);
        assert!(written.len() >= 6, "build-fmu wrote only {written:?}");
        for (name, _) in written
            .iter()
            .filter(|(n, _)| n.extension().is_some_and(|e| e == "fmu"))
        {
            let binaries = binaries_in(&out.join(name));
            for (machine_dir, _) in &builds {
                for path in [machine_dir.clone(), cargo_home(), home.clone()] {
                    let needle = path.to_string_lossy().into_owned();
                    assert!(
                        !binaries
                            .windows(needle.len())
                            .any(|w| w == needle.as_bytes()),
                        "{}: a binary names {needle}",
                        name.display()
                    );
                }
            }
        }
        outputs.push(written);
    }
    let [a, b] = &outputs[..] else { unreachable!() };
    let names = |o: &Vec<(PathBuf, Vec<u8>)>| o.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b));
    for ((name, x), (_, y)) in a.iter().zip(b) {
        assert!(x == y, "{} differs between the two builds", name.display());
    }
    eprintln!(
        "reproducible: {} files byte-identical: {:?}",
        a.len(),
        names(a)
    );
    for dir in &scratch {
        fs::remove_dir_all(dir).unwrap();
    }
}
