//! The layout's rules a compiler does not check: no import circle (in every crate of the
//! workspace, no module uses, through `crate::` or `super::` paths, outside comments and
//! tests, a module that uses it back, directly or through others: `docs/architecture.md`),
//! and the dev profile's shape in the workspace's Cargo.toml.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const CRATES: [&str; 8] = [
    "shared/src",
    "nodes/camera/src",
    "nodes/perception/src",
    "nodes/planner/src",
    "nodes/arm/src",
    "nodes/recorder/src",
    "experiments/src",
    "tests/src",
];

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// A file's module path (`runner::attempt`; `mod.rs` is its folder's module).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("inside").with_extension("");
    let parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).filter(|s| s != "mod").collect();
    parts.join("::")
}

/// The code of a file without its comments and its test module.
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or_default();
    text.lines().map(|l| l.split("//").next().unwrap_or_default()).collect::<Vec<_>>().join("\n")
}

/// The paths after `prefix` in `code`, as `a::b::c` strings.
fn paths_after<'a>(code: &'a str, prefix: &'a str) -> impl Iterator<Item = String> + 'a {
    code.match_indices(prefix).map(move |(i, _)| {
        code[i + prefix.len()..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
            .collect::<String>()
            .trim_end_matches(':')
            .to_string()
    })
}

/// Modules that use each other in a circle, per crate.
fn circles(src: &Path) -> Vec<Vec<String>> {
    let mut list = Vec::new();
    files(src, &mut list);
    let texts: BTreeMap<String, String> = list
        .iter()
        .map(|f| (module_of(src, f), code(&std::fs::read_to_string(f).expect("read"))))
        .filter(|(m, _)| m != "lib" && m != "main")
        .collect();
    let known: BTreeSet<&String> = texts.keys().collect();
    // The longest known module a path names.
    let resolve = |path: &str| -> Option<String> {
        let parts: Vec<&str> = path.split("::").collect();
        (1..=parts.len()).rev().map(|k| parts[..k].join("::")).find(|m| known.contains(m))
    };
    let mut uses: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, text) in &texts {
        let parent = m.rsplit_once("::").map(|(p, _)| p.to_string());
        let mut to: BTreeSet<String> = paths_after(text, "crate::").filter_map(|p| resolve(&p)).collect();
        for p in paths_after(text, "super::") {
            let full = match &parent {
                Some(parent) => format!("{parent}::{p}"),
                None => p,
            };
            to.extend(resolve(&full));
        }
        // A module's own children and its parent are not circles of the layout.
        to.retain(|t| t != m && !t.starts_with(&format!("{m}::")) && !m.starts_with(&format!("{t}::")));
        uses.insert(m.clone(), to);
    }
    // Strongly connected components with more than one module.
    let reach = |from: &String| -> BTreeSet<String> {
        let (mut seen, mut todo) = (BTreeSet::new(), vec![from.clone()]);
        while let Some(m) = todo.pop() {
            for n in uses.get(&m).into_iter().flatten() {
                if seen.insert(n.clone()) {
                    todo.push(n.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&String, BTreeSet<String>> = uses.keys().map(|m| (m, reach(m))).collect();
    let mut out: Vec<Vec<String>> = Vec::new();
    for m in uses.keys() {
        let ring: Vec<String> =
            uses.keys().filter(|n| reaches[m].contains(*n) && reaches[*n].contains(m)).cloned().collect();
        if ring.len() > 1 && !out.contains(&ring) {
            out.push(ring);
        }
    }
    out
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the workspace");
    let found: Vec<(&str, Vec<Vec<String>>)> =
        CRATES.iter().map(|c| (*c, circles(&root.join(c)))).filter(|(_, r)| !r.is_empty()).collect();
    assert!(found.is_empty(), "import circles: {found:?}");
}

#[test]
fn a_circle_is_found_where_there_is_one() {
    let d = std::env::temp_dir().join(format!("glint-layout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("b")).expect("dir");
    std::fs::write(d.join("lib.rs"), "pub mod a;\npub mod b;\npub mod c;\n").expect("write");
    std::fs::write(d.join("a.rs"), "use crate::b::x::Thing; // crate::c in a comment\n").expect("write");
    std::fs::write(d.join("b/mod.rs"), "pub mod x;\n").expect("write");
    std::fs::write(d.join("b/x.rs"), "pub fn f() { crate::a::g() }\n#[cfg(test)]\nmod t { use crate::c; }\n")
        .expect("write");
    std::fs::write(d.join("c.rs"), "use crate::a;\n").expect("write");
    let found = circles(&d);
    let _ = std::fs::remove_dir_all(&d);
    assert_eq!(found, vec![vec!["a".to_string(), "b::x".to_string()]]);
}

/// The dev profile's shape (Cargo.toml): what runs while building at opt-level 0, the
/// crates that run in the program at 3, each of ours at 2 with line tables. A glob
/// `[profile.dev.package."*"]` would win over `build-override` (Cargo's precedence) and
/// build every proc macro optimised; a member without its own entry would build as a
/// dependency, at 3 without line tables.
#[test]
fn every_member_names_its_own_dev_settings_and_build_time_code_is_not_optimised() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the workspace");
    let read = |p: &Path| -> toml::Table {
        toml::from_str(&std::fs::read_to_string(p).expect("a manifest")).expect("valid TOML")
    };
    let ws = read(&root.join("Cargo.toml"));
    let dev = &ws["profile"]["dev"];
    assert_eq!((dev["opt-level"].as_integer(), dev["debug"].as_bool()), (Some(3), Some(false)));
    assert_eq!(dev["build-override"]["opt-level"].as_integer(), Some(0));
    let packages = dev["package"].as_table().expect("per-package settings");
    assert!(!packages.contains_key("*"), "a glob package entry overrides build-override");
    let members = ws["workspace"]["members"].as_array().expect("members");
    assert_eq!(members.len(), CRATES.len());
    for m in members {
        let manifest = read(&root.join(m.as_str().expect("a path")).join("Cargo.toml"));
        let name = manifest["package"]["name"].as_str().expect("a name");
        let own = packages.get(name).unwrap_or_else(|| panic!("{name} has no [profile.dev.package.{name}]"));
        assert_eq!(
            (own["opt-level"].as_integer(), own["debug"].as_str()),
            (Some(2), Some("line-tables-only")),
            "{name}"
        );
    }
}
