//! The crate's modules form layers: no module imports one that imports it
//! back, directly or around a longer loop.
//!
//! The check reads `src/` as text: every `use` declaration and every
//! `crate::`, `super::` and `self::` path, each resolved to the module that
//! defines what it names (following re-exports, such as the crate root's
//! `pub use`). A file and the modules inside it are one node. Then, under
//! each module, its child modules are compared as wholes (everything in
//! `gpu/` against everything in `image/`, `gpu/plan.rs` against
//! `gpu/shade.rs`), and any loop among them fails the test with the
//! imports that make it. A module and its own submodules may use each
//! other: they are one concept.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// A module's path from the crate root (`["gpu", "plan"]`).
type ModPath = Vec<String>;

/// One module file: its children and what it imports.
#[derive(Debug, Default)]
struct Module {
    file: PathBuf,
    children: BTreeSet<String>,
    /// Names bound by `use` (any visibility): name -> the absolute path it
    /// stands for (`None` for a glob).
    bindings: HashMap<String, ModPath>,
    /// Every absolute path the file refers to, with the line it is on.
    references: Vec<(ModPath, usize)>,
}

/// Blanks out comments, string and character literals (keeping line
/// breaks, so that line numbers stay right).
fn strip(source: &str) -> String {
    let b = source.as_bytes();
    let mut out = String::with_capacity(b.len());
    let mut i = 0;
    let keep_lines = |s: &[u8], out: &mut String| {
        for &c in s {
            out.push(if c == b'\n' { '\n' } else { ' ' });
        }
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            keep_lines(&rest[..end], &mut out);
            i += end;
        } else if rest.starts_with(b"/*") {
            let mut depth = 0;
            let mut j = 0;
            while j < rest.len() {
                if rest[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if rest[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            keep_lines(&rest[..j], &mut out);
            i += j;
        } else if rest[0] == b'r'
            && (rest.get(1) == Some(&b'"') || rest.get(1) == Some(&b'#'))
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            // A raw string: r"..." or r#"..."#.
            let hashes = rest[1..].iter().take_while(|&&c| c == b'#').count();
            if rest.get(1 + hashes) != Some(&b'"') {
                out.push(rest[0] as char);
                i += 1;
                continue;
            }
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            let body = 2 + hashes;
            let end = rest[body..]
                .windows(close.len())
                .position(|w| w == close.as_slice())
                .map_or(rest.len(), |p| body + p + close.len());
            keep_lines(&rest[..end], &mut out);
            i += end;
        } else if rest[0] == b'"' {
            let mut j = 1;
            while j < rest.len() && rest[j] != b'"' {
                j += if rest[j] == b'\\' { 2 } else { 1 };
            }
            let end = (j + 1).min(rest.len());
            keep_lines(&rest[..end], &mut out);
            i += end;
        } else if rest[0] == b'\'' {
            // A character literal ('a', '\n', '\u{1F600}'), or a lifetime.
            let close = if rest.get(1) == Some(&b'\\') {
                rest[2..].iter().position(|&c| c == b'\'').map(|p| p + 2)
            } else if rest.get(2) == Some(&b'\'') {
                Some(2)
            } else {
                // A multi-byte UTF-8 character, or a lifetime.
                std::str::from_utf8(&rest[1..rest.len().min(6)])
                    .ok()
                    .or_else(|| std::str::from_utf8(&rest[1..rest.len().min(5)]).ok())
                    .and_then(|s| s.chars().next())
                    .filter(|c| !c.is_ascii())
                    .and_then(|c| {
                        let n = c.len_utf8();
                        (rest.get(1 + n) == Some(&b'\'')).then_some(1 + n)
                    })
            };
            match close {
                Some(end) => {
                    keep_lines(&rest[..=end], &mut out);
                    i += end + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            let n = std::str::from_utf8(&b[i..])
                .ok()
                .and_then(|s| s.chars().next())
                .map_or(1, char::len_utf8);
            out.push_str(&source[i..i + n]);
            i += n;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Expands a use tree (`crate::a::{self, b::{C, D as E}, *}`) into
/// (bound name, path) pairs; a glob binds `*`.
fn expand_use(tree: &str, prefix: &[String], out: &mut Vec<(String, Vec<String>)>) {
    let tree = tree.trim();
    if tree.is_empty() {
        return;
    }
    // Split at the first top-level `{`.
    if let Some(open) = tree.find('{') {
        let head = tree[..open].trim().trim_end_matches("::");
        let mut path = prefix.to_vec();
        path.extend(segments(head));
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let mut depth = 0;
        let mut start = 0;
        for (k, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand_use(&inner[start..k], &path, out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand_use(&inner[start..], &path, out);
        return;
    }
    let (path_text, alias) = match tree.split_once(" as ") {
        Some((p, a)) => (p.trim(), Some(a.trim().to_string())),
        None => (tree, None),
    };
    let mut path = prefix.to_vec();
    path.extend(segments(path_text));
    if path.last().map(String::as_str) == Some("self") {
        path.pop();
    }
    let Some(last) = path.last().cloned() else {
        return;
    };
    out.push((alias.unwrap_or(last), path));
}

fn segments(path: &str) -> Vec<String> {
    path.split("::")
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect()
}

/// Turns a path as written in module `at` into an absolute one; `None`
/// for a path into another crate.
fn absolute(at: &[String], path: &[String], children: &BTreeSet<String>) -> Option<ModPath> {
    let first = path.first()?;
    let mut base: Vec<String> = at.to_vec();
    let mut rest = path;
    match first.as_str() {
        "crate" => {
            base.clear();
            rest = &path[1..];
        }
        "self" => rest = &path[1..],
        "super" => {
            while rest.first().map(String::as_str) == Some("super") {
                base.pop()?;
                rest = &rest[1..];
            }
        }
        "" => return None,
        name if children.contains(name) => {}
        _ => return None,
    }
    base.extend(rest.iter().cloned());
    Some(base)
}

/// Reads every module file under `src` (the crate root `lib.rs`, or a
/// binary's `main.rs`).
fn read_modules(src: &Path) -> BTreeMap<ModPath, Module> {
    let mut modules = BTreeMap::new();
    let root = ["lib.rs", "main.rs"]
        .map(|f| src.join(f))
        .into_iter()
        .find(|f| f.exists())
        .unwrap_or_else(|| panic!("{}: no lib.rs or main.rs", src.display()));
    let mut stack = vec![(root, Vec::<String>::new())];
    while let Some((file, path)) = stack.pop() {
        let text =
            std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let code = strip(&text);
        let mut module = Module {
            file: file.clone(),
            ..Module::default()
        };
        // `mod name;` declarations: child files.
        let dir =
            if file.ends_with("lib.rs") || file.ends_with("main.rs") || file.ends_with("mod.rs") {
                file.parent().unwrap().to_path_buf()
            } else {
                file.with_extension("")
            };
        for line in code.lines() {
            let l = line.trim();
            let l = l
                .strip_prefix("pub ")
                .or_else(|| l.strip_prefix("pub(crate) "))
                .unwrap_or(l);
            if let Some(name) = l.strip_prefix("mod ").and_then(|r| r.strip_suffix(';')) {
                let name = name.trim().to_string();
                let child = [
                    dir.join(format!("{name}.rs")),
                    dir.join(&name).join("mod.rs"),
                ]
                .into_iter()
                .find(|p| p.exists())
                .unwrap_or_else(|| panic!("{}: mod {name}: no file", file.display()));
                let mut child_path = path.clone();
                child_path.push(name.clone());
                module.children.insert(name);
                stack.push((child, child_path));
            }
        }
        // `use` declarations, then inline paths in what is left.
        let mut uses = Vec::new();
        let mut rest = String::with_capacity(code.len());
        let mut at = 0;
        let bytes = code.as_bytes();
        while let Some(k) = code[at..].find("use ").map(|k| k + at) {
            let boundary = k == 0 || !is_ident(bytes[k - 1] as char);
            let end = code[k..].find(';').map(|e| e + k);
            match end {
                Some(end) if boundary && !code[k..end].contains('(') => {
                    let line = code[..k].matches('\n').count() + 1;
                    uses.push((code[k + 4..end].to_string(), line));
                    rest.push_str(&code[at..k]);
                    rest.extend(
                        code[k..end]
                            .chars()
                            .map(|c| if c == '\n' { '\n' } else { ' ' }),
                    );
                    at = end;
                }
                _ => {
                    rest.push_str(&code[at..k + 4]);
                    at = k + 4;
                }
            }
        }
        rest.push_str(&code[at..]);
        modules.insert(path.clone(), (module, uses, rest));
    }
    // Resolve now that every module's children are known.
    let mut out = BTreeMap::new();
    let children: HashMap<ModPath, BTreeSet<String>> = modules
        .iter()
        .map(|(p, (m, _, _))| (p.clone(), m.children.clone()))
        .collect();
    for (path, (mut module, uses, rest)) in modules {
        let kids = &children[&path];
        for (tree, line) in uses {
            let mut expanded = Vec::new();
            expand_use(&tree, &[], &mut expanded);
            for (name, written) in expanded {
                if let Some(abs) = absolute(&path, &written, kids) {
                    if name != "*" {
                        module.bindings.insert(name, abs.clone());
                    }
                    module.references.push((abs, line));
                }
            }
        }
        for (line_no, line) in rest.lines().enumerate() {
            let mut from = 0;
            while let Some(k) = ["crate::", "super::", "self::"]
                .iter()
                .filter_map(|p| line[from..].find(p).map(|k| k + from))
                .min()
            {
                let boundary = k == 0
                    || !is_ident(line.as_bytes()[k - 1] as char) && line.as_bytes()[k - 1] != b':';
                let end = line[k..]
                    .find(|c: char| !(is_ident(c) || c == ':'))
                    .map_or(line.len(), |e| e + k);
                if boundary {
                    if let Some(abs) = absolute(&path, &segments(&line[k..end]), kids) {
                        module.references.push((abs, line_no + 1));
                    }
                }
                from = end.max(k + 1);
            }
        }
        out.insert(path, module);
    }
    out
}

/// The module that defines what `path` names: modules are walked down,
/// names a module binds with `use` are followed.
fn resolve(modules: &BTreeMap<ModPath, Module>, path: &[String]) -> ModPath {
    let mut at: ModPath = Vec::new();
    let mut hops = 0;
    let mut rest: Vec<String> = path.to_vec();
    while let Some(seg) = rest.first().cloned() {
        let Some(m) = modules.get(&at) else { break };
        if m.children.contains(&seg) {
            at.push(seg);
            rest.remove(0);
        } else if let Some(target) = m.bindings.get(&seg).filter(|_| hops < 32) {
            hops += 1;
            let mut next = target.clone();
            next.extend(rest.drain(1..));
            rest = next;
            at.clear();
        } else {
            break;
        }
    }
    at
}

/// The strongly connected components of a graph given as edges (Tarjan's
/// algorithm): each a set of nodes that all reach one another.
fn strongly_connected(edges: Vec<(String, String)>) -> Vec<Vec<String>> {
    struct Walk {
        names: Vec<String>,
        succ: Vec<Vec<usize>>,
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        stack: Vec<usize>,
        on_stack: Vec<bool>,
        next: usize,
        components: Vec<Vec<String>>,
    }
    impl Walk {
        fn visit(&mut self, v: usize) {
            self.index[v] = Some(self.next);
            self.low[v] = self.next;
            self.next += 1;
            self.stack.push(v);
            self.on_stack[v] = true;
            for w in self.succ[v].clone() {
                match self.index[w] {
                    None => {
                        self.visit(w);
                        self.low[v] = self.low[v].min(self.low[w]);
                    }
                    Some(iw) if self.on_stack[w] => self.low[v] = self.low[v].min(iw),
                    Some(_) => {}
                }
            }
            if Some(self.low[v]) == self.index[v] {
                let mut component = Vec::new();
                while let Some(w) = self.stack.pop() {
                    self.on_stack[w] = false;
                    component.push(self.names[w].clone());
                    if w == v {
                        break;
                    }
                }
                self.components.push(component);
            }
        }
    }
    let names: Vec<String> = edges
        .iter()
        .flat_map(|(a, b)| [a.clone(), b.clone()])
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let at = |n: &String| names.iter().position(|m| m == n).unwrap();
    let mut succ = vec![Vec::new(); names.len()];
    for (a, b) in &edges {
        succ[at(a)].push(at(b));
    }
    let n = names.len();
    let mut walk = Walk {
        names,
        succ,
        index: vec![None; n],
        low: vec![0; n],
        stack: Vec::new(),
        on_stack: vec![false; n],
        next: 0,
        components: Vec::new(),
    };
    for v in 0..n {
        if walk.index[v].is_none() {
            walk.visit(v);
        }
    }
    walk.components
}

/// Loops among the child modules of every module: each as the modules in
/// it and, per import between two of them, the file and line.
fn loops(modules: &BTreeMap<ModPath, Module>) -> Vec<String> {
    // parent -> (from child, to child) -> evidence
    let mut edges: BTreeMap<ModPath, BTreeMap<(String, String), Vec<String>>> = BTreeMap::new();
    for (from, module) in modules {
        for (reference, line) in &module.references {
            let to = resolve(modules, reference);
            let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
            if common == from.len() || common == to.len() {
                continue; // the same module, or one inside the other
            }
            let parent = from[..common].to_vec();
            let evidence = format!(
                "{}:{line} uses {}",
                module.file.display(),
                reference.join("::")
            );
            edges
                .entry(parent)
                .or_default()
                .entry((from[common].clone(), to[common].clone()))
                .or_default()
                .push(evidence);
        }
    }
    let mut found = Vec::new();
    for (parent, graph) in &edges {
        let components = strongly_connected(graph.keys().cloned().collect());
        for component in components.into_iter().filter(|c| c.len() > 1) {
            let members: BTreeSet<String> = component.into_iter().collect();
            let name = |c: &String| {
                let mut p = parent.clone();
                p.push(c.clone());
                p.join("::")
            };
            let mut text = format!(
                "a loop among {}:",
                members.iter().map(&name).collect::<Vec<_>>().join(", ")
            );
            for ((a, b), evidence) in graph {
                if members.contains(a) && members.contains(b) {
                    text += &format!("\n  {} -> {}: {}", name(a), name(b), evidence[0]);
                    if evidence.len() > 1 {
                        text += &format!(" (and {} more)", evidence.len() - 1);
                    }
                }
            }
            found.push(text);
        }
    }
    found
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // The library, and the command line (a client of its public API).
    for (src, at_least) in [(root.join("src"), 40), (root.join("crates/cli/src"), 20)] {
        let modules = read_modules(&src);
        assert!(
            modules.len() > at_least,
            "{}: the crate's modules were found: {}",
            src.display(),
            modules.len()
        );
        let references: usize = modules.values().map(|m| m.references.len()).sum();
        assert!(references > 100, "and their imports: {references}");
        let found = loops(&modules);
        assert!(found.is_empty(), "{}: {}", src.display(), found.join("\n"));
    }
}

/// The check itself, on a small crate written out here: a path in a
/// comment or a string is no import, nor is a module's use of its parent;
/// an inline path is, and a name re-exported by the root leads to the
/// module that defines it.
#[test]
fn the_check_finds_a_loop_through_a_re_export() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    let write = |name: &str, text: &str| {
        let path = src.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    };
    write("lib.rs", "mod a;\nmod b;\nmod c;\npub use b::Thing;\n");
    write("a/mod.rs", "mod inner;\npub fn f() {}\n");
    write(
        "a/inner.rs",
        "use super::f;\npub fn g() { let _t = crate::Thing; f(); }\n",
    );
    write(
        "b.rs",
        "pub struct Thing;\nuse crate::c::{self, H as Hh};\n",
    );
    write(
        "c.rs",
        "pub struct H;\n// crate::a::f()\nfn h() { let _ = \"crate::a::f\"; let _ = r#\"crate::a\"#; }\n",
    );
    let found = loops(&read_modules(src));
    assert!(found.is_empty(), "a -> b -> c, no loop: {found:?}");

    write("c.rs", "pub struct H;\nfn h() { crate::a::f(); }\n");
    let found = loops(&read_modules(src));
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].contains("a loop among a, b, c"), "{}", found[0]);
    assert!(found[0].contains("inner.rs:2 uses Thing"), "{}", found[0]);
    assert!(found[0].contains("c.rs:2 uses a::f"), "{}", found[0]);
}
