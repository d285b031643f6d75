//! The import rules of ARCHITECTURE.md, checked on the source: every `crate::` path of a file of
//! `src/` (its `use` lines and the paths written inline, comments and unit tests left out) names a
//! module of a lower layer or of its own; the files import each other in no circle; and outside
//! `src/control/` only the sweep's lane code names the paper's controller.
//!
//! The checker reads text, as a reviewer would: a `use` group (`use crate::a::{b, c::D}`) is
//! expanded, `super::` is resolved from the file's place, and a path is attributed to the deepest
//! module file it reaches. A folder's `mod.rs` declaring and registering its children is not an
//! import (those edges are left out of the circle check).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, bottom first: a module may import only modules of lower layers (and itself).
/// Top-level modules of `src/`; ARCHITECTURE.md draws the same picture.
const LAYERS: &[&[&str]] = &[
    // The ground floor: small shared things.
    &[
        "math",
        "input_file",
        "atomic_file",
        "telemetry",
        "web_state",
        "web_files",
    ],
    // The error every input reports (a file's too).
    &["error"],
    // One description per setting, and the registry of plug-in kinds.
    &["settings"],
    &["registry"],
    // The plant and the plug-ins.
    &["model"],
    &[
        "reference",
        "disturbance",
        "mismatch",
        "sensors",
        "wind",
        "events",
    ],
    &["control"],
    // A scenario gathers them; the simulation flies it.
    &["scenario"],
    &["sim"],
    // Views.
    &["export", "share"],
    &["plots", "render"],
    &["figures"],
    &["sweep"],
    &["app"],
    &["web", "cli", "main"],
];

/// Files outside `src/control/` allowed to name the paper's controller, and why.
const ADP_ALLOWED: &[(&str, &str)] = &[(
    "src/sim/batch.rs",
    "the sweep's lanes fly the paper's law itself, four samples per instruction stream",
)];

/// What names the paper's controller or asks for it by name.
const ADP_NAMES: &[&str] = &[
    "control::adp",
    ".adp()",
    ".adp_mut()",
    "as_adp()",
    "AdpConfig",
    "AdpController",
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// A source file: its path (relative, with `/`) and text.
struct Source {
    path: String,
    text: String,
}

fn sources(root: &Path) -> Vec<Source> {
    fn walk(dir: &Path, root: &Path, out: &mut Vec<Source>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .expect("read src/")
            .map(|e| e.expect("entry").path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, root, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                let rel = p.strip_prefix(root).expect("under root");
                out.push(Source {
                    path: rel.to_string_lossy().replace('\\', "/"),
                    text: std::fs::read_to_string(&p).expect("read source"),
                });
            }
        }
    }
    let mut out = Vec::new();
    walk(&root.join("src"), root, &mut out);
    out
}

/// The module path of a file: `src/app/state/mod.rs` -> `[app, state]`, `src/math.rs` ->
/// `[math]`, `src/lib.rs` -> `[]`, `src/main.rs` and `src/cli.rs` (the binary) -> `[main]`, `[cli]`.
fn module_of(path: &str) -> Vec<String> {
    let rel = path.strip_prefix("src/").unwrap_or(path);
    let rel = rel.strip_suffix(".rs").unwrap_or(rel);
    let mut parts: Vec<String> = rel.split('/').map(str::to_string).collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    if parts == ["lib"] {
        parts.clear();
    }
    parts
}

/// The text without comments and without the unit tests at the end (`#[cfg(test)] mod tests`).
fn code_of(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Expands one `use` tree (`a::{b, c::{d, e}}`) into its paths.
fn expand_use(tree: &str) -> Vec<String> {
    let tree: String = tree.chars().filter(|c| !c.is_whitespace()).collect();
    let Some(open) = tree.find('{') else {
        return vec![tree];
    };
    let prefix = &tree[..open];
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    // Split the inner list at top-level commas.
    let (mut depth, mut start, mut items) = (0, 0, Vec::new());
    for (i, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&inner[start..]);
    items
        .into_iter()
        .filter(|i| !i.is_empty())
        .flat_map(|i| {
            expand_use(i)
                .into_iter()
                .map(move |p| format!("{prefix}{p}"))
        })
        .collect()
}

/// Every module path a file's code names: its `use` trees expanded, and the `crate::`,
/// `super::` and (in the binary) `quadsim::` paths written inline.
fn paths_named(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    // `use` statements (possibly over several lines, ending at `;`).
    let mut rest = code;
    while let Some(i) = rest.find("use ") {
        let before = rest[..i].chars().last();
        let after = &rest[i + 4..];
        if before.is_none_or(|c| !(c.is_alphanumeric() || c == '_'))
            && let Some(end) = after.find(';')
        {
            out.extend(expand_use(&after[..end]));
        }
        rest = after;
    }
    // Inline paths.
    for root in ["crate::", "super::", "quadsim::"] {
        let mut rest = code;
        while let Some(i) = rest.find(root) {
            let before = rest[..i].chars().last();
            let tail = &rest[i..];
            let end = tail
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(tail.len());
            if before.is_none_or(|c| !(c.is_alphanumeric() || c == '_' || c == '$')) {
                out.push(tail[..end].to_string());
            }
            rest = &tail[root.len()..];
        }
    }
    out
}

/// The module a path names from the file `from` (module path), as a module path, or `None` for a
/// path outside the crate.
fn target_module(from: &[String], path: &str, in_binary: bool) -> Option<Vec<String>> {
    let mut segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
    let mut base: Vec<String> = match segs.first().copied() {
        Some("crate") => {
            segs.remove(0);
            Vec::new()
        }
        Some("quadsim") if in_binary => {
            segs.remove(0);
            Vec::new()
        }
        Some("super") => {
            let mut b = from.to_vec();
            while segs.first() == Some(&"super") {
                segs.remove(0);
                b.pop();
            }
            b
        }
        _ => return None,
    };
    base.extend(segs.iter().map(|s| s.to_string()));
    Some(base)
}

/// The deepest module file of `modules` that `target` lies in.
fn resolve<'a>(modules: &'a BTreeSet<Vec<String>>, target: &[String]) -> Option<&'a Vec<String>> {
    (0..=target.len())
        .rev()
        .map(|n| target[..n].to_vec())
        .find_map(|p| modules.get(&p))
}

/// What is wrong with a tree of sources: layer violations, circles, ADP names outside control.
fn violations(sources: &[Source]) -> Vec<String> {
    let modules: BTreeSet<Vec<String>> = sources.iter().map(|s| module_of(&s.path)).collect();
    let file_of: BTreeMap<Vec<String>, &str> = sources
        .iter()
        .map(|s| (module_of(&s.path), s.path.as_str()))
        .collect();
    let mut problems = Vec::new();
    let mut edges: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for s in sources {
        let from = module_of(&s.path);
        let in_binary = s.path == "src/main.rs" || s.path == "src/cli.rs";
        let code = code_of(&s.text);
        for p in paths_named(&code) {
            let Some(target) = target_module(&from, &p, in_binary) else {
                continue;
            };
            let Some(to) = resolve(&modules, &target) else {
                continue;
            };
            if *to == from || to.is_empty() {
                continue;
            }
            // A folder's mod.rs declaring and registering its own children is not an import.
            if to.starts_with(&from) && s.path.ends_with("mod.rs") {
                continue;
            }
            let (a, b) = (from.first(), to.first());
            if let (Some(a), Some(b)) = (a, b)
                && a != b
            {
                match (layer_of(a), layer_of(b)) {
                    (Some(la), Some(lb)) if lb >= la => problems.push(format!(
                        "{}: imports `{p}` ({b}, layer {lb}), not below {a} (layer {la})",
                        s.path
                    )),
                    (None, _) => problems.push(format!("{}: module {a} has no layer", s.path)),
                    (_, None) => problems.push(format!("{}: module {b} has no layer", s.path)),
                    _ => {}
                }
            }
            if let Some(file) = file_of.get(to) {
                edges.entry(s.path.as_str()).or_default().insert(file);
            }
        }
        if !s.path.starts_with("src/control/") && !ADP_ALLOWED.iter().any(|(f, _)| *f == s.path) {
            for name in ADP_NAMES {
                if code.contains(name) {
                    problems.push(format!(
                        "{}: names the paper's controller (`{name}`) outside src/control/",
                        s.path
                    ));
                }
            }
        }
    }
    problems.extend(circles(&edges));
    // A path named twice (in a `use` and inline) is one problem.
    let mut seen = BTreeSet::new();
    problems.retain(|p| seen.insert(p.clone()));
    problems
}

/// The circles of the file graph (Tarjan's strongly connected components of more than one file).
fn circles(edges: &BTreeMap<&str, BTreeSet<&str>>) -> Vec<String> {
    struct Tarjan<'a> {
        edges: &'a BTreeMap<&'a str, BTreeSet<&'a str>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        out: Vec<Vec<&'a str>>,
    }
    impl<'a> Tarjan<'a> {
        fn visit(&mut self, v: &'a str) {
            let i = self.index.len();
            self.index.insert(v, i);
            self.low.insert(v, i);
            self.stack.push(v);
            self.on_stack.insert(v);
            for &w in self.edges.get(v).into_iter().flatten() {
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let lw = self.low[w];
                    let lv = self.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(lw);
                } else if self.on_stack.contains(w) {
                    let iw = self.index[w];
                    let lv = self.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(iw);
                }
            }
            if self.low[v] == self.index[v] {
                let mut scc = Vec::new();
                while let Some(w) = self.stack.pop() {
                    self.on_stack.remove(w);
                    scc.push(w);
                    if w == v {
                        break;
                    }
                }
                if scc.len() > 1 {
                    scc.sort();
                    self.out.push(scc);
                }
            }
        }
    }
    let mut t = Tarjan {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    for &v in edges.keys() {
        if !t.index.contains_key(v) {
            t.visit(v);
        }
    }
    t.out
        .into_iter()
        .map(|c| format!("a circle of imports: {}", c.join(" -> ")))
        .collect()
}

#[test]
fn the_source_follows_the_layers_with_no_circle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sources = sources(root);
    assert!(sources.len() > 50, "found {} files", sources.len());
    let problems = violations(&sources);
    assert!(
        problems.is_empty(),
        "ARCHITECTURE.md's import rules are broken:\n{}",
        problems.join("\n")
    );
}

#[test]
fn every_top_level_module_has_a_layer() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for s in sources(root) {
        if let Some(top) = module_of(&s.path).first() {
            assert!(layer_of(top).is_some(), "{}: no layer for {top}", s.path);
        }
    }
}

fn tree(files: &[(&str, &str)]) -> Vec<Source> {
    files
        .iter()
        .map(|(p, t)| Source {
            path: p.to_string(),
            text: t.to_string(),
        })
        .collect()
}

#[test]
fn the_checker_finds_an_upward_import_a_circle_and_the_paper_controller_by_name() {
    // The checker itself: each kind of violation is found in a small tree made for it.
    let upward = tree(&[
        ("src/settings.rs", "use crate::scenario::ScenarioError;\n"),
        ("src/scenario.rs", "pub struct Scenario;\n"),
    ]);
    let p = violations(&upward);
    assert!(
        p.iter()
            .any(|m| m.contains("src/settings.rs") && m.contains("scenario")),
        "{p:?}"
    );

    let circle = tree(&[
        ("src/app/mod.rs", "pub mod a;\npub mod b;\n"),
        ("src/app/a.rs", "use super::b::B;\npub struct A;\n"),
        (
            "src/app/b.rs",
            "use super::{\n    a::A,\n    c,\n};\npub struct B;\n",
        ),
    ]);
    let p = violations(&circle);
    assert!(
        p.iter().any(|m| m.contains("circle")
            && m.contains("src/app/a.rs")
            && m.contains("src/app/b.rs")),
        "{p:?}"
    );

    let by_name = tree(&[
        ("src/control/adp/mod.rs", "pub struct AdpConfig;\n"),
        (
            "src/sweep/runner.rs",
            "fn f(s: &Spec) -> bool { s.controller.adp().is_some() }\n",
        ),
    ]);
    let p = violations(&by_name);
    assert!(p.iter().any(|m| m.contains("src/sweep/runner.rs")), "{p:?}");

    // Comments, unit tests and a mod.rs registering its children are not imports.
    let fine = tree(&[
        (
            "src/settings.rs",
            "// see crate::scenario::Scenario\n#[cfg(test)]\nmod tests {\n    use crate::scenario::Scenario;\n}\n",
        ),
        ("src/scenario.rs", "use crate::settings::Setting;\n"),
        (
            "src/control/mod.rs",
            "pub mod pd;\nuse pd::PdConfig;\nconst K: &[&str] = &[];\n",
        ),
        ("src/control/pd.rs", "use super::K;\n"),
    ]);
    assert_eq!(violations(&fine), Vec::<String>::new());
}
