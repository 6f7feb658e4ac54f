//! The shape of the code a reviewer reads first: no function of the daemon, the bridges or
//! the sampler longer than [`LIMIT`] lines (a function is counted from its `fn` line to the
//! brace that closes it, as rustfmt lays it out; test modules, at a file's end, are left out).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::path::{Path, PathBuf};

/// The longest a function may be.
const LIMIT: usize = 60;

/// Where the limit holds.
const PLACES: [&str; 4] = [
    "crates/bsproxy-server/src",
    "crates/bsproxy-zenoh/src",
    "crates/bsproxy-foxglove/src",
    "crates/bsproxy-sampler/src",
];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs")
            && path.file_name().is_some_and(|n| n != "tests.rs")
        {
            out.push(path);
        }
    }
}

/// A line without its strings and its comment, for counting braces.
fn code(line: &str) -> String {
    let mut out = String::new();
    let mut chars = line.chars().peekable();
    let mut in_string = false;
    while let Some(c) = chars.next() {
        match c {
            '\\' if in_string => {
                chars.next();
            }
            '"' => in_string = !in_string,
            '/' if !in_string && chars.peek() == Some(&'/') => break,
            c if !in_string => out.push(c),
            _ => {}
        }
    }
    out
}

/// Whether `line` starts a function with a body.
fn starts_fn(line: &str) -> bool {
    let words: Vec<&str> = line.split_whitespace().collect();
    let fn_at = words.iter().position(|w| *w == "fn");
    let modifiers = [
        "pub",
        "pub(crate)",
        "pub(super)",
        "const",
        "async",
        "unsafe",
    ];
    fn_at.is_some_and(|at| words[..at].iter().all(|w| modifiers.contains(w)))
        && !line.trim_end().ends_with(';')
}

/// The functions of `text` longer than the limit: (lines, line number, first line).
fn long_functions(text: &str) -> Vec<(usize, usize, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut long = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() == "#[cfg(test)]" {
            break;
        }
        if !starts_fn(lines[i]) {
            i += 1;
            continue;
        }
        let (mut depth, mut started, mut j) = (0i64, false, i);
        while j < lines.len() {
            let c = code(lines[j]);
            depth += c.matches('{').count() as i64 - c.matches('}').count() as i64;
            started |= c.contains('{');
            if started && depth <= 0 {
                break;
            }
            j += 1;
        }
        let n = j - i + 1;
        if n > LIMIT {
            long.push((n, i + 1, lines[i].trim().to_string()));
        }
        i = j + 1;
    }
    long
}

#[test]
fn no_function_of_the_daemon_or_the_bridges_is_longer_than_sixty_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for place in PLACES {
        sources(&root.join(place), &mut files);
    }
    assert!(files.len() > 50, "{} files", files.len());
    let mut over = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        for (n, at, first) in long_functions(&text) {
            over.push(format!("{n} lines: {}:{at} {first}", file.display()));
        }
    }
    assert!(
        over.is_empty(),
        "cut these into named steps:\n{}",
        over.join("\n")
    );
}

#[test]
fn the_count_sees_a_long_function_and_skips_strings_and_tests() {
    let body = "    let x = \"{ not a brace\"; // nor this {\n".repeat(LIMIT);
    let text = format!("pub async fn long() {{\n{body}}}\n\nfn short() {{}}\n");
    let found = long_functions(&text);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].0, LIMIT + 2);
    let tested = format!("#[cfg(test)]\nmod tests {{\n{text}}}\n");
    assert!(long_functions(&tested).is_empty());
}

/// A module's path in its crate (`session::error`) for a source file, `None` for the root.
fn module_of(src: &Path, file: &Path) -> Option<Vec<String>> {
    let rel = file.strip_prefix(src).ok()?.with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    (!parts.is_empty() && parts != ["lib"] && parts != ["main"]).then_some(parts)
}

/// What `text` (a file's code before its tests, comments left out) names as `crate::a::b`.
fn crate_paths(text: &str) -> Vec<Vec<String>> {
    let code = text.split("#[cfg(test)]").next().unwrap_or_default();
    let mut paths = Vec::new();
    for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
        for (at, _) in line.match_indices("crate::") {
            let rest = &line[at + "crate::".len()..];
            let path: Vec<String> = rest
                .split("::")
                .map(|seg| {
                    seg.chars()
                        .take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')
                        .collect::<String>()
                })
                .take_while(|seg| !seg.is_empty())
                .collect();
            if !path.is_empty() {
                paths.push(path);
            }
        }
    }
    paths
}

/// The modules of a crate that reach each other both ways (through any number of steps):
/// an edge joins two siblings under their common parent.
fn circles(src: &Path) -> Vec<String> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let mut edges: std::collections::BTreeSet<(String, String)> = Default::default();
    for file in &files {
        let Some(me) = module_of(src, file) else {
            continue;
        };
        for target in crate_paths(&std::fs::read_to_string(file).unwrap()) {
            let common = me.iter().zip(&target).take_while(|(a, b)| a == b).count();
            if common < me.len() && common < target.len() {
                edges.insert((me[..=common].join("::"), target[..=common].join("::")));
            }
        }
    }
    let reaches = |from: &str, to: &str| {
        let mut seen = std::collections::BTreeSet::new();
        let mut todo = vec![from.to_string()];
        while let Some(at) = todo.pop() {
            for (a, b) in &edges {
                if *a == at && seen.insert(b.clone()) {
                    todo.push(b.clone());
                }
            }
        }
        seen.contains(to)
    };
    edges
        .iter()
        .filter(|(a, b)| a < b && reaches(b, a))
        .map(|(a, b)| format!("{a} <-> {b}"))
        .collect()
}

#[test]
fn no_module_of_a_crate_reaches_back_to_one_that_uses_it() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates");
    let mut found = Vec::new();
    for entry in std::fs::read_dir(&crates).unwrap().flatten() {
        let src = entry.path().join("src");
        if src.is_dir() {
            for circle in circles(&src) {
                found.push(format!("{}: {circle}", entry.file_name().to_string_lossy()));
            }
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}
