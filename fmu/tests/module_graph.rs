//! Both crates read downward only: the module list in each crate root's documentation
//! (fmu/src/lib.rs, model/src/lib.rs) is the reading order, each module with the modules it
//! uses. This test reads the sources, a module being `src/NAME.rs` or every file under the
//! folder `src/NAME/`, and fails when a module uses one listed after it (a back-edge), uses
//! one it does not declare, reaches an item of the crate root (`crate::Item`: the root is above
//! every module), is missing from the list, or (in fmu's generic layer) names a variant.
//! Each crate also gets a back-edge injected into its real sources, which the check must see.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What one crate's graph check needs.
struct Crate {
    src: PathBuf,
    /// Modules outside the documented graph: what the graph must not know.
    outside: &'static [&'static str],
    /// Words no module of the graph may name (the variants and the test variants).
    forbidden: &'static [&'static str],
}

fn fmu() -> Crate {
    Crate {
        src: Path::new(env!("CARGO_MANIFEST_DIR")).join("src"),
        outside: &["testing", "variants"],
        forbidden: &[
            "GimbalPlant",
            "GimbalController",
            "GimbalClosedLoop",
            "Lag",
            "Foreign",
        ],
    }
}

fn model() -> Crate {
    Crate {
        src: Path::new(env!("CARGO_MANIFEST_DIR")).join("../model/src"),
        outside: &[],
        forbidden: &[],
    }
}

/// (module, declared dependencies) in the documented order of the crate root `lib`.
fn documented(lib: &str) -> Vec<(String, BTreeSet<String>)> {
    let block = lib
        .split("//! ```text")
        .nth(1)
        .and_then(|b| b.split("//! ```").next())
        .expect("lib.rs documents the module graph in a ```text block");
    block
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(|l| {
            let (name, rest) = l.split_once(char::is_whitespace).expect("name [deps] text");
            let deps = rest
                .trim_start()
                .strip_prefix('[')
                .and_then(|r| r.split_once(']'))
                .unwrap_or_else(|| panic!("{name}: dependencies in [...] expected: {l}"))
                .0;
            (
                name.to_owned(),
                deps.split_whitespace().map(str::to_owned).collect(),
            )
        })
        .collect()
}

/// The code of a source file without comments (doc links are not dependencies) and without
/// its unit tests (`#[cfg(test)] mod tests`, which may use any module).
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(at) => &text[..at],
        None => text,
    };
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// What `text` reaches through `crate::` and `$crate::` paths: modules (lowercase) and items
/// of the crate root (anything else, e.g. `crate::VARIANTS`).
fn uses(text: &str) -> (BTreeSet<String>, BTreeSet<String>) {
    let code = code(text);
    let names: Vec<String> = code
        .match_indices("crate::")
        .map(|(i, m)| {
            code[i + m.len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect::<String>()
        })
        .filter(|n| !n.is_empty())
        .collect();
    let (modules, items) = names
        .into_iter()
        .partition(|n| n.chars().next().is_some_and(char::is_lowercase));
    (modules, items)
}

/// The sources of every module of the crate: `src/NAME.rs` and the `.rs` files under
/// `src/NAME/`, by module name (the root `lib.rs` excluded).
fn modules(src: &Path) -> BTreeMap<String, Vec<(PathBuf, String)>> {
    fn files(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut out: BTreeMap<String, Vec<(PathBuf, String)>> = BTreeMap::new();
    for entry in std::fs::read_dir(src).unwrap() {
        let path = entry.unwrap().path();
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()).map(str::to_owned) else {
            continue;
        };
        let mut paths = Vec::new();
        if path.is_dir() {
            files(&path, &mut paths);
        } else if path.extension().is_some_and(|e| e == "rs") && stem != "lib" {
            paths.push(path);
        }
        for p in paths {
            let text =
                std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            out.entry(stem.clone()).or_default().push((p, text));
        }
    }
    out
}

/// Every problem of the crate's graph; `inject` is (module, code) appended to that module's
/// first file, ahead of its code (so outside its unit tests).
fn problems(krate: &Crate, inject: Option<(&str, &str)>) -> Vec<String> {
    let lib = std::fs::read_to_string(krate.src.join("lib.rs")).unwrap();
    let order = documented(&lib);
    let names: Vec<&str> = order.iter().map(|(n, _)| n.as_str()).collect();
    let mut sources = modules(&krate.src);
    if let Some((module, extra)) = inject {
        let files = sources.get_mut(module).expect("the injected module exists");
        files[0].1.insert_str(0, extra);
    }
    let mut problems = Vec::new();
    for name in sources.keys() {
        if !krate.outside.contains(&name.as_str()) && !names.contains(&name.as_str()) {
            problems.push(format!("module {name} is not in lib.rs's module graph"));
        }
    }
    for (rank, (name, declared)) in order.iter().enumerate() {
        let files = sources
            .get(name)
            .unwrap_or_else(|| panic!("lib.rs lists {name}, which has no source"));
        let mut actual = BTreeSet::new();
        for (path, text) in files {
            let (modules, items) = uses(text);
            actual.extend(modules.into_iter().filter(|m| m != name));
            for item in items {
                problems.push(format!(
                    "{} uses crate::{item}, an item of the crate root, which is above every module: use it from the module that defines it",
                    path.display()
                ));
            }
            let code = code(text);
            for word in krate.forbidden {
                if code
                    .split(|c: char| !c.is_alphanumeric() && c != '_')
                    .any(|w| w == *word)
                {
                    problems.push(format!("{} names the variant {word}", path.display()));
                }
            }
        }
        for m in &actual {
            match names.iter().position(|n| n == m) {
                Some(r) if r < rank => {}
                Some(_) => problems.push(format!("{name} uses {m}, listed after it: a back-edge")),
                None => problems.push(format!(
                    "{name} uses crate::{m}, which is not a module of the graph"
                )),
            }
        }
        if &actual != declared {
            problems.push(format!(
                "{name}: the code uses {actual:?}, lib.rs declares {declared:?}"
            ));
        }
    }
    problems
}

fn assert_clean(krate: &Crate) {
    let problems = problems(krate, None);
    assert!(
        problems.is_empty(),
        "module graph of {}:\n  {}",
        krate.src.display(),
        problems.join("\n  ")
    );
}

/// `inject` into the real sources of `krate` gives a problem containing `expected`.
fn assert_caught(krate: &Crate, inject: (&str, &str), expected: &str) {
    let problems = problems(krate, Some(inject));
    assert!(
        problems.iter().any(|p| p.contains(expected)),
        "{inject:?} not caught as {expected:?}: {problems:?}"
    );
}

#[test]
fn the_fmu_layer_depends_only_downward_and_knows_no_variant() {
    assert_clean(&fmu());
}

#[test]
fn the_model_depends_only_downward() {
    assert_clean(&model());
}

#[test]
fn an_injected_back_edge_is_caught_in_each_crate() {
    let fmu = fmu();
    assert_caught(
        &fmu,
        ("xml", "\nuse crate::registry::VariantEntry;\n"),
        "xml uses registry, listed after it: a back-edge",
    );
    assert_caught(
        &fmu,
        ("xml", "\nfn f() -> crate::VariableSummary { todo!() }\n"),
        "uses crate::VariableSummary, an item of the crate root",
    );
    assert_caught(
        &fmu,
        ("instance", "\nconst X: &str = \"GimbalPlant\";\n"),
        "names the variant GimbalPlant",
    );
    let model = model();
    assert_caught(
        &model,
        ("armature", "\nuse crate::plant::Plant;\n"),
        "armature uses plant, listed after it: a back-edge",
    );
    assert_caught(
        &model,
        ("design", "\nuse crate::controller::ControllerParams;\n"),
        "design uses controller, listed after it: a back-edge",
    );
}

#[test]
fn a_folder_module_is_one_node_of_the_graph() {
    let dir = std::env::temp_dir().join(format!("module_graph_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("upper")).unwrap();
    let lib = "//! ```text\n//! lower []  x\n//! upper [lower]  y\n//! ```\n";
    std::fs::write(dir.join("lib.rs"), lib).unwrap();
    std::fs::write(dir.join("lower.rs"), "").unwrap();
    std::fs::write(dir.join("upper/mod.rs"), "mod part;\n").unwrap();
    std::fs::write(dir.join("upper/part.rs"), "use crate::lower::X;\n").unwrap();
    let krate = Crate {
        src: dir.clone(),
        outside: &[],
        forbidden: &[],
    };
    assert!(
        problems(&krate, None).is_empty(),
        "{:?}",
        problems(&krate, None)
    );
    assert_caught(
        &krate,
        ("lower", "use crate::upper::Y;"),
        "lower uses upper, listed after it",
    );
    std::fs::write(
        dir.join("upper/part.rs"),
        "use crate::lower::X;\nuse crate::upper::Z;\nfn f() { crate::other::g() }\n",
    )
    .unwrap();
    let found = problems(&krate, None);
    assert!(
        found
            .iter()
            .any(|p| p.contains("upper uses crate::other, which is not a module")),
        "a file inside the folder counts for the folder's module: {found:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_parser_reads_paths_not_comments() {
    let text = "//! see [`crate::fmi2`]\nuse crate::instance::Instance;\nlet x = $crate::registry::f();\nlet v = crate::VARIANTS;\n#[cfg(test)]\nmod tests {\n    use crate::later::X;\n}\n";
    let (modules, items) = uses(text);
    assert_eq!(
        modules,
        ["instance", "registry"]
            .map(str::to_owned)
            .into_iter()
            .collect()
    );
    assert_eq!(items, ["VARIANTS".to_owned()].into_iter().collect());
}
