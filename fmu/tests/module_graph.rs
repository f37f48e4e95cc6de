//! The generic FMI layer reads downward only (issue 11 item 1): the module list in the crate
//! root's documentation is the reading order, each module with the modules it uses. This test
//! reads the sources and fails when a module uses one listed after it (a back-edge), uses one
//! it does not declare, is missing from the list, or names the variants or a test variant.

use std::collections::BTreeSet;
use std::path::Path;

/// (module, declared dependencies) in the documented order.
fn documented() -> Vec<(String, BTreeSet<String>)> {
    let lib = include_str!("../src/lib.rs");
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

/// The code of a source file without comments (doc links are not dependencies).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The crate modules `text` uses: `crate::m` and `$crate::m` paths.
fn uses(text: &str) -> BTreeSet<String> {
    let code = code(text);
    code.match_indices("crate::")
        .map(|(i, m)| {
            code[i + m.len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect::<String>()
        })
        .filter(|m| m.chars().next().is_some_and(char::is_lowercase))
        .collect()
}

#[test]
fn the_generic_layer_depends_only_downward_and_knows_no_variant() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let order = documented();
    let names: Vec<&str> = order.iter().map(|(n, _)| n.as_str()).collect();
    let mut problems = Vec::new();
    // Every module file of the layer is in the list (lib.rs is the root; variants/ and the
    // in-crate test variants are what the layer must not know).
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        if path.extension().is_some_and(|e| e == "rs")
            && !["lib", "testing"].contains(&stem)
            && !names.contains(&stem)
        {
            problems.push(format!("src/{stem}.rs is not in lib.rs's module graph"));
        }
    }
    for (rank, (name, declared)) in order.iter().enumerate() {
        let path = src.join(format!("{name}.rs"));
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let actual: BTreeSet<String> = uses(&text).into_iter().filter(|m| m != name).collect();
        for m in &actual {
            match names.iter().position(|n| n == m) {
                Some(r) if r < rank => {}
                Some(_) => problems.push(format!("{name} uses {m}, listed after it: a back-edge")),
                None => problems.push(format!(
                    "{name} uses crate::{m}, which is not a module of the layer"
                )),
            }
        }
        if &actual != declared {
            problems.push(format!(
                "{name}: the code uses {actual:?}, lib.rs declares {declared:?}"
            ));
        }
        let code = code(&text);
        for word in [
            "GimbalPlant",
            "GimbalController",
            "GimbalClosedLoop",
            "Lag",
            "Foreign",
        ] {
            if code
                .split(|c: char| !c.is_alphanumeric() && c != '_')
                .any(|w| w == word)
            {
                problems.push(format!("{name} names the variant {word}"));
            }
        }
    }
    assert!(
        problems.is_empty(),
        "module graph:\n  {}",
        problems.join("\n  ")
    );
}

#[test]
fn the_checker_sees_a_back_edge() {
    // The parser itself: a use of a later module is found, a doc link is not.
    let text =
        "//! see [`crate::fmi2`]\nuse crate::instance::Instance;\nlet x = $crate::registry::f();";
    let found = uses(text);
    assert_eq!(
        found,
        ["instance", "registry"]
            .map(str::to_owned)
            .into_iter()
            .collect()
    );
}
