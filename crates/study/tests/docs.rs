//! The Rust examples of docs/converge.md and docs/stability.md are the doctests of
//! `drape_study::converge` and `drape_study::stability` (which `cargo test` compiles), word for word, so
//! the documents cannot show code that does not build.

use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The first ```` ```rust,no_run ```` block of a Markdown file, without its hidden (`# `) lines.
fn markdown_example(path: &str) -> String {
    let text = std::fs::read_to_string(root().join(path)).unwrap();
    let fence = "```rust,no_run\n";
    let start = text
        .find(fence)
        .unwrap_or_else(|| panic!("{path}: no {fence} block"))
        + fence.len();
    let end = start + text[start..].find("\n```").expect("a closed block");
    // without its hidden (`# `) lines, as the doctest is compared
    text[start..end]
        .lines()
        .filter(|l| !l.starts_with("# "))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A module's `//! ```no_run` doctest, without its hidden (`# `) lines.
fn doctest(path: &str) -> String {
    let text = std::fs::read_to_string(root().join(path)).unwrap();
    let lines: Vec<&str> = text
        .lines()
        .skip_while(|l| *l != "//! ```no_run")
        .skip(1)
        .take_while(|l| *l != "//! ```")
        .map(|l| {
            l.strip_prefix("//! ")
                .or(l.strip_prefix("//!"))
                .unwrap_or(l)
        })
        .filter(|l| !l.starts_with("# "))
        .collect();
    assert!(!lines.is_empty(), "{path}: no no_run doctest");
    lines.join("\n")
}

#[test]
fn the_documents_show_the_doctests() {
    for (doc, src) in [
        ("docs/converge.md", "crates/study/src/converge/mod.rs"),
        ("docs/stability.md", "crates/study/src/stability/mod.rs"),
    ] {
        assert_eq!(
            markdown_example(doc),
            doctest(src),
            "{doc}'s example differs from the doctest in {src}: copy one into the other"
        );
    }
}
