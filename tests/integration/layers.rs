//! The library's folders are layers that depend one way (`crates/flexbeam/src/lib.rs`): a
//! module names (`crate::<layer>::...`) only its own layer and the layers below it.

use std::path::{Path, PathBuf};

/// Each layer with the layers it may import from, from the bottom up.
const ALLOWED: &[(&str, &[&str])] = &[
    ("format", &[]),
    ("solve", &["format"]),
    ("model", &["format", "solve"]),
    ("fe", &["format", "solve", "model"]),
    ("time", &["format", "solve", "model", "fe"]),
    ("analysis", &["format", "solve", "model", "fe", "time"]),
    ("output", &["format", "solve", "model", "fe", "time", "analysis"]),
    ("study", &["format", "solve", "model", "fe", "time", "analysis", "output"]),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The layers a source text names in code (comments left out): every `crate::<name>`.
fn named_layers(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for (i, _) in code.match_indices("crate::") {
            let name: String = code[i + 7..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            found.push((n + 1, name));
        }
    }
    found
}

#[test]
fn layers_depend_one_way() {
    let src = Path::new(crate::common::REPO).join("crates/flexbeam/src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut upward = Vec::new();
    for file in &files {
        let relative = file.strip_prefix(&src).unwrap();
        if relative == Path::new("lib.rs") {
            continue;
        }
        let layer = relative.iter().next().unwrap().to_str().unwrap().trim_end_matches(".rs");
        let allowed = ALLOWED
            .iter()
            .find(|(l, _)| *l == layer)
            .unwrap_or_else(|| panic!("{}: a folder not in the table of layers", relative.display()))
            .1;
        for (line, name) in named_layers(&std::fs::read_to_string(file).unwrap()) {
            if name != layer && !allowed.contains(&name.as_str()) {
                upward.push(format!("{}:{line}: {layer} imports {name}", relative.display()));
            }
        }
    }
    assert!(files.len() > 20, "read the library's sources ({} files)", files.len());
    assert!(upward.is_empty(), "imports against the direction of the layers:\n{}", upward.join("\n"));
}

#[test]
fn the_layer_reader_sees_code_and_skips_comments() {
    let text = "use crate::fe::assembly::LinearSystem;\n/// see [`crate::study`]\nlet x = crate::time::linear::f(); \
        // crate::output\n";
    let names: Vec<String> = named_layers(text).into_iter().map(|(_, n)| n).collect();
    assert_eq!(names, ["fe", "time"]);
}
