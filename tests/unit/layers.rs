//! The library's layers (docs/architecture.md): a module imports only from layers below it or
//! beside it, and the top-level modules import each other without a cycle. Read from the
//! sources: every `crate::name` outside comments, including grouped `use crate::{a, b}`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Layer of each top-level module of the library (`cli` and `main.rs` are the binary's).
const LAYERS: &[(&str, u32)] = &[
    ("particles", 1),
    ("neighbors", 1),
    ("solver", 1),
    ("io", 1),
    ("viz", 4),
    ("sampling", 1),
    ("grid", 2),
    ("mls", 2),
    ("integrate", 2),
    ("forces", 3),
    ("transitions", 3),
    ("reseed", 3),
    ("scene", 3),
    ("coupling", 4),
    ("mesh", 4),
    ("step", 5),
    ("sim", 6),
    ("validate", 6),
    ("proptest", 6),
];

fn layer(m: &str) -> Option<u32> {
    LAYERS.iter().find(|(n, _)| *n == m).map(|(_, l)| *l)
}

/// The source without `//` comments (doc comments included) and string literals.
fn code_of(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let mut in_str = false;
        let mut prev = ' ';
        let mut kept = String::new();
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if !in_str && c == '/' && chars.get(i + 1) == Some(&'/') {
                break;
            }
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                kept.push(c);
            }
            prev = c;
            i += 1;
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// Top-level module names referenced through `crate::` in `code`.
fn references(code: &str) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    for (pos, _) in code.match_indices("crate::") {
        let rest = &code[pos + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // `crate::{a::x, b, c::{y, z}}`: the names at brace depth 0.
            let mut depth = 0;
            let mut start = true;
            for (k, ch) in group.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => start = true,
                    c if start && depth == 0 && (c.is_alphanumeric() || c == '_') => {
                        refs.insert(ident(&group[k..]));
                        start = false;
                    }
                    _ => {}
                }
            }
        } else {
            let name = ident(rest);
            if !name.is_empty() {
                refs.insert(name);
            }
        }
    }
    refs
}

fn walk(dir: &Path, files: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src is readable") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            walk(&p, files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p);
        }
    }
}

/// `module → modules it imports`, for the library's top-level modules.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    walk(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).expect("under src");
        let first = rel
            .components()
            .next()
            .and_then(|c| c.as_os_str().to_str())
            .expect("a name")
            .trim_end_matches(".rs")
            .to_string();
        if matches!(first.as_str(), "lib" | "main" | "cli") {
            continue;
        }
        let text = std::fs::read_to_string(&f).expect("readable");
        let refs = references(&code_of(&text));
        graph
            .entry(first.clone())
            .or_default()
            .extend(refs.into_iter().filter(|r| *r != first));
    }
    graph
}

#[test]
fn the_reference_reader_finds_plain_and_grouped_imports() {
    let code = code_of(
        "use crate::grid::MacGrid;\nuse crate::{solver::{A, B}, io};\n// crate::sim\nlet s = \"crate::step\";",
    );
    let r = references(&code);
    assert_eq!(
        r.into_iter().collect::<Vec<_>>(),
        vec!["grid".to_string(), "io".into(), "solver".into()]
    );
}

#[test]
fn no_module_imports_from_a_layer_above_it() {
    let graph = imports();
    for m in graph.keys() {
        assert!(layer(m).is_some(), "module `{m}` has no layer in LAYERS");
    }
    let mut upward = Vec::new();
    for (m, refs) in &graph {
        let lm = layer(m).expect("checked");
        for r in refs {
            match layer(r) {
                Some(lr) if lr > lm => upward.push(format!("{m} (layer {lm}) → {r} (layer {lr})")),
                None => upward.push(format!("{m} → unknown module {r}")),
                _ => {}
            }
        }
    }
    assert!(upward.is_empty(), "imports upwards: {upward:#?}");
}

#[test]
fn top_level_modules_import_each_other_without_a_cycle() {
    let graph = imports();
    // Depth-first search for a back edge.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(m) {
            Some(1) => {
                let k = path.iter().position(|p| p == m).expect("on the path");
                let mut cycle = path[k..].to_vec();
                cycle.push(m.to_string());
                return Some(cycle);
            }
            Some(2) => return None,
            _ => {}
        }
        state.insert(m.to_string(), 1);
        path.push(m.to_string());
        for r in graph.get(m).into_iter().flatten() {
            if let Some(c) = visit(r, graph, state, path) {
                return Some(c);
            }
        }
        path.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in graph.keys() {
        let mut path = Vec::new();
        if let Some(c) = visit(m, &graph, &mut state, &mut path) {
            panic!("import cycle: {}", c.join(" → "));
        }
    }
}
