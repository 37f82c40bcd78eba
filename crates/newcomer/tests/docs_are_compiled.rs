//! Every guide in `docs/` that holds a Rust code block is compiled as a doctest of this crate: a guide
//! added without its `include_str!` in `src/lib.rs`, or a code block whose language is not stated, fails
//! here instead of drifting.

use std::fs;
use std::path::Path;

/// The attributes rustdoc accepts on a Rust block; a fence with only these (or nothing) is compiled.
const RUSTDOC: [&str; 8] = [
    "rust",
    "ignore",
    "no_run",
    "should_panic",
    "compile_fail",
    "edition2021",
    "edition2024",
    "",
];

/// The info strings of the code fences of a Markdown text, in order (opening fences only).
fn fences(text: &str) -> Vec<String> {
    let mut open = false;
    let mut info = Vec::new();
    for line in text.lines() {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix("```") {
            if !open {
                info.push(rest.trim().to_string());
            }
            open = !open;
        }
    }
    info
}

fn is_rust(info: &str) -> bool {
    info.split(',').all(|a| RUSTDOC.contains(&a.trim()))
}

#[test]
fn every_guide_with_a_rust_block_is_a_doctest_of_this_crate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let lib = fs::read_to_string(root.join("crates/newcomer/src/lib.rs")).unwrap();
    let mut guides_with_rust = 0;
    let mut missing = Vec::new();
    for entry in fs::read_dir(root.join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = fs::read_to_string(&path).unwrap();
        if fences(&text).iter().any(|i| is_rust(i)) {
            guides_with_rust += 1;
            let name = path.file_name().unwrap().to_str().unwrap();
            if !lib.contains(&format!("include_str!(\"../../../docs/{name}\")")) {
                missing.push(name.to_string());
            }
        }
    }
    assert!(
        missing.is_empty(),
        "add to crates/newcomer/src/lib.rs: {missing:?}"
    );
    // adding-a-term.md and mesh.md hold Rust examples today: the scan must see them.
    assert!(guides_with_rust >= 2, "{guides_with_rust}");
}

#[test]
fn an_ignored_block_says_why_on_its_first_line() {
    // `ignore` only for a fragment that cannot stand alone, with a one-line reason as its first line.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for entry in fs::read_dir(root.join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let t = l.trim_start();
            if t.starts_with("```") && t.contains("ignore") && is_rust(&t[3..]) {
                let next = lines.get(i + 1).map(|s| s.trim_start()).unwrap_or("");
                assert!(
                    next.starts_with("//"),
                    "{}:{}: say why the block is ignored",
                    path.display(),
                    i + 1
                );
            }
        }
    }
}

#[test]
fn the_scan_tells_rust_from_other_blocks() {
    let text = "```\nlet a = 1;\n```\n```text\nx\n```\n```rust,no_run\n```\n```toml\n[a]\n```\n";
    let info = fences(text);
    assert_eq!(info, ["", "text", "rust,no_run", "toml"]);
    let rust: Vec<bool> = info.iter().map(|i| is_rust(i)).collect();
    assert_eq!(rust, [true, false, true, false]);
}
