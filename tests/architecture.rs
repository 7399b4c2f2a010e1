//! The house stays one-way: every library module may use only the layers below it (the table in
//! [`ALLOWED`], the order `src/lib.rs` documents), and the library carries no command line.
//!
//! The check reads `src/` (or `$ELLITRACK_ARCH_SRC`, to run it on another tree) and resolves
//! every `crate::…` and `super::…` path outside comments to a module.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Each module and the modules it may use. Folders are one module each (`vision`, `io`,
/// `filter`, `geometry`), except `track`, whose pure parts are layers of their own below the
/// tracker in `track/mod.rs` (with `track/multi.rs`, several trackers on one camera motion).
const ALLOWED: &[(&str, &[&str])] = &[
    ("geometry", &[]),
    ("filter", &["geometry"]),
    ("config", &["geometry", "filter"]),
    ("error", &["config", "filter"]),
    ("track::result", &["geometry"]),
    ("track::premise", &["config", "filter", "geometry", "track::result"]),
    ("track::lifecycle", &["config", "error", "filter", "geometry", "track::result", "track::premise"]),
    ("vision", &["config", "error", "geometry", "track::result", "track::premise"]),
    ("io", &["config", "error", "geometry", "track::result"]),
    ("plot", &["error", "io"]),
    ("eval", &["error", "geometry", "io", "plot", "track::result"]),
    (
        "track",
        &[
            "config",
            "error",
            "filter",
            "geometry",
            "io",
            "track::lifecycle",
            "track::premise",
            "track::result",
            "vision",
        ],
    ),
    ("run", &["config", "error", "eval", "geometry", "io", "track", "track::result", "vision"]),
    ("offline", &["error", "filter", "geometry", "io"]),
    ("simulate", &["error", "filter", "geometry", "io", "plot"]),
    ("synth", &["error", "geometry", "io"]),
    ("batch", &["config", "error", "eval", "geometry", "io", "plot", "run"]),
];

/// Words that must not appear in library code (outside comments): the command line is the
/// binary's, and the library reports through `log` and its errors, never by printing.
const NOT_IN_LIBRARY: &[&str] = &["clap::", "anyhow", "println!", "eprintln!", "print!(", "eprint!("];

/// The module a source file belongs to, from its path under `src/` (`None`: not the library's).
fn module_of(rel: &str) -> Option<String> {
    let rel = rel.strip_suffix(".rs")?;
    let parts: Vec<&str> = rel.split('/').collect();
    match parts.as_slice() {
        ["lib"] | ["main"] => None,
        ["cli", ..] => None,
        // The tracker layer: one tracker, and several on one camera motion.
        ["track", "mod" | "multi"] => Some("track".into()),
        ["track", sub] => Some(format!("track::{sub}")),
        [one] => Some((*one).to_string()),
        [folder, ..] => Some((*folder).to_string()),
        [] => None,
    }
}

/// The module a path `crate::first::second…` names.
fn module_named(first: &str, second: Option<&str>) -> String {
    match (first, second) {
        ("track", Some(s @ ("result" | "premise" | "lifecycle"))) => format!("track::{s}"),
        _ => first.to_string(),
    }
}

fn ident(s: &str) -> &str {
    let end = s.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(s.len());
    &s[..end]
}

/// The modules a file's code refers to (comments left out).
fn references(rel: &str, text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    // `super::x` in `a/b.rs` is `crate::a::x`; in `a/mod.rs` or a top-level file it leaves the
    // library's folders only for `crate` itself, which `crate::` covers.
    let parent: Vec<&str> = {
        let p: Vec<&str> = rel.trim_end_matches(".rs").split('/').collect();
        if p.last() == Some(&"mod") {
            p[..p.len().saturating_sub(2)].to_vec()
        } else {
            p[..p.len() - 1].to_vec()
        }
    };
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        if line.trim_start().starts_with("//") || code.trim() == "use super::*;" {
            continue;
        }
        for (prefix, base) in [("crate::", Vec::new()), ("super::", parent.clone())] {
            let mut rest = code;
            while let Some(i) = rest.find(prefix) {
                // not part of a longer identifier (`ellitrack::…` in docs is fine, `my_crate::` too)
                let before = rest[..i].chars().last();
                rest = &rest[i + prefix.len()..];
                if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
                    continue;
                }
                let names: Vec<String> = if let Some(group) = rest.strip_prefix('{') {
                    let inner = &group[..group.find('}').unwrap_or(group.len())];
                    inner.split(',').map(|n| n.trim().to_string()).filter(|n| !n.is_empty()).collect()
                } else {
                    vec![rest.to_string()]
                };
                for n in names {
                    let mut segs: Vec<String> = base.iter().map(|s| s.to_string()).collect();
                    let first = ident(&n).to_string();
                    let tail = n[first.len()..].strip_prefix("::").map(|t| ident(t).to_string());
                    segs.push(first);
                    if let Some(t) = tail.filter(|t| !t.is_empty()) {
                        segs.push(t);
                    }
                    if segs.is_empty() || segs[0].is_empty() || segs[0] == "self" {
                        continue;
                    }
                    out.insert(module_named(&segs[0], segs.get(1).map(String::as_str)));
                }
            }
        }
    }
    out
}

/// Every rule broken by `files` (path under `src/`, contents).
fn violations(files: &[(String, String)]) -> Vec<String> {
    let mut bad = Vec::new();
    for (rel, text) in files {
        let Some(module) = module_of(rel) else { continue };
        let Some((_, allowed)) = ALLOWED.iter().find(|(m, _)| *m == module) else {
            bad.push(format!("{rel}: module {module} is not in the layer table of tests/architecture.rs"));
            continue;
        };
        for r in references(rel, text) {
            if r != module && !allowed.contains(&r.as_str()) {
                bad.push(format!("{rel}: {module} uses {r}, which is not below it"));
            }
        }
        for line in text.lines().filter(|l| !l.trim_start().starts_with("//")) {
            let code = line.split("//").next().unwrap_or("");
            for w in NOT_IN_LIBRARY {
                if code.contains(w) {
                    bad.push(format!("{rel}: the library says {w:?}: {}", line.trim()));
                }
            }
        }
    }
    bad
}

fn read_tree(root: &Path) -> Vec<(String, String)> {
    fn walk(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, root, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
                out.push((rel, std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(root, root, &mut out);
    out
}

#[test]
fn every_module_uses_only_the_layers_below_it() {
    let root = std::env::var_os("ELLITRACK_ARCH_SRC")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    let files = read_tree(&root);
    assert!(files.len() > 20, "read only {} files under {}", files.len(), root.display());
    let bad = violations(&files);
    assert!(bad.is_empty(), "the house is not one-way:\n{}", bad.join("\n"));
}

#[test]
fn the_table_itself_points_one_way() {
    // A module may only use modules listed before it: then no cycle can hide in the table.
    for (i, (m, allowed)) in ALLOWED.iter().enumerate() {
        for a in *allowed {
            let j = ALLOWED.iter().position(|(n, _)| n == a).unwrap_or_else(|| panic!("{m} allows unknown {a}"));
            assert!(j < i, "{m} may use {a}, listed after it");
        }
    }
}

#[test]
fn the_check_catches_upward_imports_and_a_library_command_line() {
    let f = |rel: &str, text: &str| vec![(rel.to_string(), text.to_string())];
    // What main looked like before the layers: output used the tracker's result type.
    assert_eq!(violations(&f("io/output.rs", "use crate::track::Tracker;\n")).len(), 1);
    // The result leaf may not reach into vision (by a path or a group, or by `super::`).
    assert_eq!(violations(&f("track/result.rs", "use crate::{geometry::BBox, vision::detect::Gate};\n")).len(), 1);
    assert_eq!(violations(&f("track/lifecycle.rs", "use super::Tracker;\n")).len(), 1);
    assert_eq!(violations(&f("config.rs", "#[derive(clap::ValueEnum)]\n")).len(), 1);
    // An unregistered module is reported; comments and tests' `use super::*` are not code.
    assert_eq!(violations(&f("pipeline.rs", "")).len(), 1);
    assert!(violations(&f("io/video.rs", "// see crate::track::Tracker\nuse super::*;\n")).is_empty());
    assert!(violations(&f("vision/detect/dcf.rs", "use super::{DetectInput, Gate};\nuse crate::io::x;\n")).len() == 1);
}
