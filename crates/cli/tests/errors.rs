//! Bad input: a clear message with the place, exit code 2, and nothing written.

mod common;

use common::*;

fn assert_nothing_written(out: &std::path::Path) {
    assert!(
        !out.exists(),
        "{} must not exist after a failed validation",
        out.display()
    );
}

#[test]
fn a_missing_scene_file_is_named_and_nothing_is_written() {
    let dir = temp_dir("missing");
    let out = dir.join("out");
    let o = run(drape()
        .args(["run", "no/such/scene.toml", "--out"])
        .arg(&out));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("no/such/scene.toml"), "{}", stderr(&o));
    assert_nothing_written(&out);
    // Nor under the default directory.
    let o = run(drape().current_dir(&dir).args(["run", "no_such.toml"]));
    assert_exit(&o, 2);
    assert_nothing_written(&dir.join("drape-out"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_toml_syntax_error_gives_file_line_and_nothing_is_written() {
    let dir = temp_dir("syntax");
    let text = std::fs::read_to_string(scene("default.toml")).unwrap();
    // Break line 3 (whatever it holds): an unterminated string.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    while lines.len() < 3 {
        lines.push(String::new());
    }
    lines[2] = "broken = \"unterminated".into();
    let path = write_scene(&dir, "broken.toml", &lines.join("\n"));
    let out = dir.join("out");
    let o = run(drape().arg("run").arg(&path).arg("--out").arg(&out));
    assert_exit(&o, 2);
    let err = stderr(&o);
    assert!(err.contains("broken.toml:3"), "file:line in {err}");
    assert_nothing_written(&out);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unknown_key_gives_file_line_for_every_command() {
    let dir = temp_dir("unknown-key");
    let text = std::fs::read_to_string(scene("default.toml")).unwrap();
    let path = write_scene(&dir, "typo.toml", &format!("nonsense_key = 3\n{text}"));
    for cmd in ["check", "info"] {
        let o = run(drape().current_dir(&dir).arg(cmd).arg(&path));
        assert_exit(&o, 2);
        let err = stderr(&o);
        assert!(err.contains("typo.toml:1"), "{cmd}: file:line in {err}");
        assert!(err.contains("nonsense_key"), "{cmd}: the key in {err}");
    }
    let out = dir.join("out");
    let o = run(drape()
        .current_dir(&dir)
        .arg("run")
        .arg(&path)
        .arg("--out")
        .arg(&out));
    assert_exit(&o, 2);
    let err = stderr(&o);
    assert!(err.contains("typo.toml:1"), "file:line in {err}");
    assert!(err.contains("nonsense_key"), "the key in {err}");
    assert_nothing_written(&out);
    assert_nothing_written(&dir.join("drape-out"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_output_path_that_is_a_file_is_refused_before_running() {
    let dir = temp_dir("out-file");
    let file = write_scene(&dir, "occupied", "keep me");
    let o = run(drape().args(["run", "--steps", "1", "--out"]).arg(&file));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("not a directory"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_usage_exits_2() {
    for args in [
        &["run", "--steps", "0"][..],
        &["run", "--steps", "-3"],
        &["run", "--no-such-option"],
        &["frobnicate"],
    ] {
        let dir = temp_dir("usage");
        let o = run(drape().current_dir(&dir).args(args));
        assert_exit(&o, 2);
        assert!(!stderr(&o).is_empty());
        assert_nothing_written(&dir.join("drape-out"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn steps_on_a_static_scene_is_refused() {
    let dir = temp_dir("static-steps");
    let out = dir.join("out");
    let o = run(drape()
        .arg("run")
        .arg(scene("membrane_static.toml"))
        .args(["--steps", "3", "--out"])
        .arg(&out));
    assert_exit(&o, 2);
    assert!(stderr(&o).contains("--steps"), "{}", stderr(&o));
    assert_nothing_written(&out);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unknown_output_format_names_key_value_and_choices_and_nothing_is_written() {
    let dir = temp_dir("format");
    let text = std::fs::read_to_string(scene("default.toml")).unwrap();
    let text = text.replacen("[output]\n", "[output]\nformat = \"vtk-binary\"\n", 1);
    let line = text[..text.find("vtk-binary").unwrap()]
        .matches('\n')
        .count()
        + 1;
    let path = write_scene(&dir, "format.toml", &text);
    let out = dir.join("out");
    let o = run(drape().arg("run").arg(&path).arg("--out").arg(&out));
    assert_exit(&o, 2);
    let err = stderr(&o);
    for needle in [
        format!("format.toml:{line}"),
        "format".to_string(),
        "`vtk-binary`".to_string(),
        "ascii, binary, binary-zlib".to_string(),
    ] {
        assert!(err.contains(&needle), "{needle} in {err}");
    }
    assert_nothing_written(&out);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad usage reads like every other error (docs/cli.md): one paragraph starting with `drape: error:`,
/// clap's message kept, its Usage block (one form of the command, misleading after "cannot be used
/// with") replaced by a pointer to --help; exit 2 and nothing written.
#[test]
fn bad_usage_is_one_paragraph_naming_the_option() {
    let dir = temp_dir("usage");
    let out = dir.join("out");
    let cases: [(&[&str], &str); 3] = [
        (&["run", "--bogus"], "--bogus"),
        (&["run", "--resume", "somewhere", "scene.toml"], "--resume"),
        (&["run", "--steps", "-3"], "-3"),
    ];
    for (args, named) in cases {
        let o = run(drape().current_dir(&dir).args(args));
        assert_exit(&o, 2);
        let err = stderr(&o);
        assert!(err.starts_with("drape: error: "), "{args:?}: {err}");
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: one paragraph: {err}"
        );
        assert!(err.contains(named), "{args:?} names {named}: {err}");
        assert!(!err.contains("Usage:"), "{args:?}: {err}");
        assert!(err.contains("--help"), "{args:?}: {err}");
    }
    assert_nothing_written(&out);
    assert_nothing_written(&dir.join("drape-out"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A DRAPE_MEMORY_AVAILABLE that is not a positive number is bad input, not silently ignored.
#[test]
fn a_memory_override_that_is_not_a_number_is_refused() {
    let dir = temp_dir("memory_env");
    for v in ["abc", "-1", "0", "nan"] {
        let o = run(drape()
            .current_dir(&dir)
            .env("DRAPE_MEMORY_AVAILABLE", v)
            .arg("run"));
        assert_exit(&o, 2);
        let err = stderr(&o);
        assert!(
            err.starts_with("drape: error: DRAPE_MEMORY_AVAILABLE"),
            "{v}: {err}"
        );
        assert_nothing_written(&dir.join("drape-out"));
    }
    let o = run(drape()
        .current_dir(&dir)
        .env("DRAPE_MEMORY_AVAILABLE", "8")
        .args(["info"]));
    assert_exit(&o, 0);
    std::fs::remove_dir_all(&dir).unwrap();
}
