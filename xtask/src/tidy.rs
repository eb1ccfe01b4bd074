//! Tidy checks on the workspace layout: every crate's dependencies must be
//! allowed by the dependency table of `docs/architecture.md` (read from
//! that file: it is the one source of truth), versions live only in the
//! root manifest, every crate opts into the workspace lints, and every
//! source file opens with a `//!` line.

use std::fs;
use std::path::{Path, PathBuf};

/// Allowed dependencies of one crate, as a row of the table in
/// `docs/architecture.md`.
#[derive(Clone, Debug, Default, PartialEq)]
struct Rule {
    name: String,
    workspace: Vec<String>,
    external: Vec<String>,
    dev_only: Vec<String>,
}

/// The file whose table is the dependency rules.
const ARCHITECTURE: &str = "docs/architecture.md";

/// The rows of the dependency table: every Markdown table row whose first
/// cell is a crate name in backticks (or `*`, the rules of every crate).
/// The last three cells are the workspace, external and dev-only
/// dependencies, comma-separated (`—` for none); the cells are read from
/// the right, so the description may hold `|` itself.
fn parse_rules(text: &str) -> Result<Vec<Rule>, String> {
    let mut rules = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if !line.starts_with("| `") {
            continue;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if cells.len() < 5 {
            return Err(format!("{ARCHITECTURE}:{}: a crate row needs 5 cells", k + 1));
        }
        let list = |c: &str| -> Vec<String> {
            c.split(',')
                .map(|x| x.trim().trim_matches('`').to_owned())
                .filter(|x| !x.is_empty() && x != "—" && x != "-")
                .collect()
        };
        let n = cells.len();
        rules.push(Rule {
            name: cells[0].trim_matches('`').to_owned(),
            workspace: list(cells[n - 3]),
            external: list(cells[n - 2]),
            dev_only: list(cells[n - 1]),
        });
    }
    if rules.is_empty() {
        return Err(format!("{ARCHITECTURE}: no dependency table"));
    }
    Ok(rules)
}

/// One dependency as written in a manifest.
#[derive(Debug)]
struct Dep {
    name: String,
    section: String,
    line: usize,
    text: String,
}

/// Which dependency table a `[section]` header opens, if any, and a
/// dependency named in the header itself (`[dependencies.foo]`).
fn dep_section(header: &str) -> Option<(String, Option<String>)> {
    let h = header.trim().trim_start_matches('[').trim_end_matches(']').trim();
    // `target.'cfg(..)'.dependencies` counts like `dependencies`.
    let h = match h.rfind("dependencies") {
        Some(k) if h.starts_with("target.") => &h[k..],
        _ => h,
    };
    for kind in ["dependencies", "dev-dependencies", "build-dependencies"] {
        if h == kind {
            return Some((kind.to_owned(), None));
        }
        if let Some(rest) = h.strip_prefix(&format!("{kind}.")) {
            return Some((kind.to_owned(), Some(rest.trim_matches('"').to_owned())));
        }
    }
    None
}

/// The dependencies of a manifest, from a line-based reading that covers
/// the forms this workspace uses (`x.workspace = true`, `x = { … }`,
/// `[dependencies.x]`).
fn parse_deps(text: &str) -> Vec<Dep> {
    let mut out = Vec::new();
    let mut section: Option<String> = None;
    // Inside `[dependencies.x]`: the body belongs to the dependency `x`.
    let mut in_named = false;
    for (k, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        if line.starts_with('[') {
            section = None;
            in_named = false;
            if let Some((kind, named)) = dep_section(line) {
                if let Some(name) = named {
                    out.push(Dep { name, section: kind, line: k + 1, text: raw.to_owned() });
                    in_named = true;
                } else {
                    section = Some(kind);
                }
            }
            continue;
        }
        if in_named {
            if let Some(d) = out.last_mut() {
                d.text.push('\n');
                d.text.push_str(raw);
            }
        } else if let Some(kind) = &section {
            if let Some((key, _)) = line.split_once('=') {
                let name = key.trim().split('.').next().unwrap_or("").trim_matches('"');
                out.push(Dep {
                    name: name.to_owned(),
                    section: kind.clone(),
                    line: k + 1,
                    text: raw.to_owned(),
                });
            }
        }
    }
    out
}

/// The workspace root (the parent of this crate).
pub(crate) fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_owned()
}

/// Every problem found, as human-readable lines (empty = tidy).
pub(crate) fn check(root: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    let rules = match fs::read_to_string(root.join(ARCHITECTURE)) {
        Ok(t) => match parse_rules(&t) {
            Ok(r) => r,
            Err(e) => return vec![e],
        },
        Err(e) => return vec![format!("{}: {e}", root.join(ARCHITECTURE).display())],
    };
    let every = rules.iter().find(|r| r.name == "*").cloned().unwrap_or_default();
    problems.extend(module_docs(root));
    let mut manifests = Vec::new();
    match fs::read_dir(root.join("crates")) {
        Ok(rd) => {
            for e in rd.flatten() {
                let p = e.path().join("Cargo.toml");
                if p.is_file() {
                    manifests.push((e.file_name().to_string_lossy().into_owned(), p));
                }
            }
        }
        Err(e) => problems.push(format!("{}: {e}", root.join("crates").display())),
    }
    manifests.push(("xtask".to_owned(), root.join("xtask/Cargo.toml")));
    manifests.sort();
    let workspace_crates: Vec<&str> =
        rules.iter().map(|r| r.name.as_str()).filter(|n| *n != "*").collect();
    for (dir, path) in manifests {
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                problems.push(format!("{}: {e}", path.display()));
                continue;
            }
        };
        let Some(rule) = rules.iter().find(|r| r.name == dir) else {
            problems.push(format!(
                "{}: crate `{dir}` is not in the dependency table of {ARCHITECTURE}",
                path.display()
            ));
            continue;
        };
        let package_name = text
            .lines()
            .find_map(|l| l.trim().strip_prefix("name = ").map(|n| n.trim_matches('"').to_owned()));
        if package_name.as_deref() != Some(dir.as_str()) {
            problems.push(format!(
                "{}: package name {package_name:?} differs from the directory `{dir}`",
                path.display()
            ));
        }
        if !text.contains("[lints]\nworkspace = true") {
            problems.push(format!("{}: missing `[lints] workspace = true`", path.display()));
        }
        for dep in parse_deps(&text) {
            let where_ = format!("{}:{}", path.display(), dep.line);
            let is_ws = workspace_crates.contains(&dep.name.as_str());
            let has = |v: &[String]| v.contains(&dep.name);
            let dev = dep.section == "dev-dependencies";
            let allowed = has(&rule.workspace)
                || has(&rule.external)
                || has(&every.external)
                || (dev && (has(&rule.dev_only) || has(&every.dev_only)));
            if !allowed {
                let kind = if is_ws { "dependency edge" } else { "external crate" };
                problems.push(format!(
                    "{where_}: {kind} `{dir}` -> `{}` ({}) is not allowed by the table",
                    dep.name, dep.section
                ));
            }
            if !dep.text.contains("workspace = true") {
                problems.push(format!(
                    "{where_}: `{}` must use `.workspace = true` (versions live in the root manifest)",
                    dep.name
                ));
            }
        }
    }
    problems
}

/// Every Rust source file of the workspace (crates, xtask, fuzz targets)
/// opens with a `//!` line saying what it is.
fn module_docs(root: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    let mut stack: Vec<PathBuf> =
        ["crates", "xtask", "fuzz/fuzz_targets"].iter().map(|d| root.join(d)).collect();
    while let Some(dir) = stack.pop() {
        let Ok(rd) = fs::read_dir(&dir) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n != "target") {
                    stack.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "rs") {
                let first = fs::read_to_string(&p)
                    .ok()
                    .and_then(|t| t.lines().find(|l| !l.trim().is_empty()).map(str::to_owned));
                if !first.is_some_and(|l| l.starts_with("//!")) {
                    problems.push(format!(
                        "{}: the file must open with a `//!` line saying what it is",
                        p.display()
                    ));
                }
            }
        }
    }
    problems.sort();
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tidy() {
        let problems = check(&workspace_root());
        assert!(problems.is_empty(), "tidy found problems:\n{}", problems.join("\n"));
    }

    #[test]
    fn the_checker_catches_forbidden_edges() {
        let text = "[package]\nname = \"geometry\"\n[dependencies]\nglam.workspace = true\n\
                    rayon = \"1\"\nmaxflow.workspace = true\n[dev-dependencies.proptest]\nworkspace = true\n";
        let deps = parse_deps(text);
        let names: Vec<_> = deps.iter().map(|d| (d.name.as_str(), d.section.as_str())).collect();
        assert_eq!(
            names,
            [
                ("glam", "dependencies"),
                ("rayon", "dependencies"),
                ("maxflow", "dependencies"),
                ("proptest", "dev-dependencies")
            ]
        );
        // Put the manifest in a scratch workspace and run the whole check.
        let dir = std::env::temp_dir().join(format!("tidy-test-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(dir.join("crates/geometry")).unwrap();
        fs::create_dir_all(dir.join("xtask")).unwrap();
        fs::write(dir.join("crates/geometry/Cargo.toml"), text).unwrap();
        fs::create_dir_all(dir.join("docs")).unwrap();
        fs::write(
            dir.join(ARCHITECTURE),
            "| crate | owns | ws | ext | dev |\n| --- | --- | --- | --- | --- |\n\
             | `*` | all | — | thiserror | proptest |\n\
             | `geometry` | poses, \\|X ∩ π\\| | — | glam | — |\n\
             | `maxflow` | flows | — | — | — |\n| `xtask` | commands | — | — | — |\n",
        )
        .unwrap();
        fs::create_dir_all(dir.join("xtask/src")).unwrap();
        fs::write(dir.join("xtask/src/main.rs"), "fn main() {}\n").unwrap();
        fs::write(
            dir.join("xtask/Cargo.toml"),
            "[package]\nname = \"xtask\"\n[lints]\nworkspace = true\n",
        )
        .unwrap();
        let problems = check(&dir);
        fs::remove_dir_all(&dir).unwrap();
        let joined = problems.join("\n");
        assert!(joined.contains("external crate `geometry` -> `rayon`"), "{joined}");
        assert!(joined.contains("dependency edge `geometry` -> `maxflow`"), "{joined}");
        assert!(joined.contains("`rayon` must use `.workspace = true`"), "{joined}");
        assert!(joined.contains("geometry/Cargo.toml: missing `[lints]"), "{joined}");
        assert!(!joined.contains("proptest"), "{joined}");
        assert!(joined.contains("main.rs: the file must open with a `//!` line"), "{joined}");
    }
}
