//! Tidy checks on the workspace layout: every crate's dependencies must be
//! allowed by the dependency table of `docs/architecture.md` (which follows
//! the design card), versions live only in the root manifest, and every
//! crate opts into the workspace lints.

use std::fs;
use std::path::{Path, PathBuf};

/// Allowed dependencies of one crate.
struct Rule {
    name: &'static str,
    workspace: &'static [&'static str],
    external: &'static [&'static str],
}

/// The dependency table. Keep it in step with `docs/architecture.md`; an
/// edge not listed there fails the tidy test.
const RULES: &[Rule] = &[
    Rule { name: "geometry", workspace: &[], external: &["glam", "serde", "serde_json"] },
    Rule { name: "crf-core", workspace: &[], external: &[] },
    Rule { name: "maxflow", workspace: &["crf-core"], external: &[] },
    Rule { name: "superpixel", workspace: &[], external: &["image", "rayon"] },
    Rule {
        name: "hog3d",
        workspace: &["geometry"],
        external: &["image", "glam", "serde", "serde_json", "rayon"],
    },
    Rule { name: "volume-bounds", workspace: &["geometry"], external: &["spade", "glam"] },
    Rule { name: "bnb-pose", workspace: &["geometry"], external: &["rayon"] },
    Rule { name: "ssvm-learn", workspace: &[], external: &["faer", "serde", "rayon"] },
    Rule {
        name: "appearance",
        workspace: &["superpixel"],
        external: &["image", "faer", "rayon", "serde", "serde_json"],
    },
    Rule { name: "synth", workspace: &["geometry"], external: &["image", "rayon", "glam"] },
    Rule {
        name: "datasets",
        workspace: &["geometry"],
        external: &["image", "serde", "serde_json", "flate2", "glam"],
    },
    Rule {
        name: "pipeline",
        workspace: &[
            "geometry",
            "crf-core",
            "maxflow",
            "superpixel",
            "hog3d",
            "volume-bounds",
            "bnb-pose",
            "ssvm-learn",
            "appearance",
            "synth",
            "datasets",
        ],
        external: &["image", "glam", "rayon", "serde", "serde_json"],
    },
    Rule {
        name: "xtask",
        workspace: &["pipeline", "datasets", "synth", "geometry"],
        external: &["clap", "indicatif", "plotters", "serde", "serde_json", "rayon", "image"],
    },
];

/// Allowed in every library crate: the error derive (design.md §6).
const EVERYWHERE: &[&str] = &["thiserror"];
/// Allowed as dev-dependencies of any crate, besides its normal ones.
const DEV_ONLY: &[&str] = &["criterion", "proptest", "serde_json"];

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
    let workspace_crates: Vec<&str> = RULES.iter().map(|r| r.name).collect();
    for (dir, path) in manifests {
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                problems.push(format!("{}: {e}", path.display()));
                continue;
            }
        };
        let Some(rule) = RULES.iter().find(|r| r.name == dir) else {
            problems.push(format!(
                "{}: crate `{dir}` is not in the dependency table (xtask/src/tidy.rs, docs/architecture.md)",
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
            let allowed = if is_ws {
                rule.workspace.contains(&dep.name.as_str())
            } else {
                rule.external.contains(&dep.name.as_str())
                    || EVERYWHERE.contains(&dep.name.as_str())
                    || (dep.section == "dev-dependencies" && DEV_ONLY.contains(&dep.name.as_str()))
            };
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
    }
}
