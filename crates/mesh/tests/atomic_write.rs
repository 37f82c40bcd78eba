//! `atomic_write`: the target holds the old content or the complete new one, and no temporary file stays.

mod common;

use std::io;

use common::{listing, scratch_dir};
use drape_mesh::io::{WriteError, atomic_write};

#[test]
fn successful_write_creates_the_file_and_leaves_no_temporary() {
    let dir = scratch_dir("atomic_success");
    let path = dir.join("out.txt");
    atomic_write(&path, |w| w.write_all(b"hello\n")).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"hello\n");
    assert_eq!(listing(&dir), ["out.txt"]);
    atomic_write(&path, |w| w.write_all(b"replaced")).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"replaced");
    assert_eq!(listing(&dir), ["out.txt"]);
}

#[test]
fn error_inside_the_closure_leaves_no_file() {
    let dir = scratch_dir("atomic_error_new");
    let path = dir.join("never.vtu");
    let err = atomic_write(&path, |w| {
        w.write_all(b"partial content")?;
        Err(io::Error::other("simulated failure halfway"))
    })
    .unwrap_err();
    match &err {
        WriteError::Io { path: p, source } => {
            assert_eq!(p, &path);
            assert!(source.to_string().contains("simulated failure halfway"));
        }
        other => panic!("expected WriteError::Io, got {other:?}"),
    }
    assert!(err.to_string().contains("never.vtu"), "{err}");
    assert!(listing(&dir).is_empty(), "left behind: {:?}", listing(&dir));
}

#[test]
fn error_inside_the_closure_does_not_clobber_an_existing_file() {
    let dir = scratch_dir("atomic_error_existing");
    let path = dir.join("frame.vtu");
    std::fs::write(&path, b"the good old frame").unwrap();
    // Write more than the buffer holds, so that part of the new content has reached the temp file.
    let result = atomic_write(&path, |w| {
        for _ in 0..10_000 {
            w.write_all(b"garbage garbage garbage\n")?;
        }
        Err(io::Error::other("disk full (simulated)"))
    });
    assert!(result.is_err());
    assert_eq!(std::fs::read(&path).unwrap(), b"the good old frame");
    assert_eq!(listing(&dir), ["frame.vtu"]);
}

#[test]
fn missing_directory_is_an_error_naming_the_path() {
    let dir = scratch_dir("atomic_missing_dir");
    let path = dir.join("no/such/dir/out.txt");
    let err = atomic_write(&path, |w| w.write_all(b"x")).unwrap_err();
    assert!(err.to_string().contains("no/such/dir/out.txt"), "{err}");
    assert!(listing(&dir).is_empty());
}

#[test]
fn a_directory_as_target_is_an_error_and_is_left_alone() {
    let dir = scratch_dir("atomic_dir_target");
    let target = dir.join("sub");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("keep"), b"k").unwrap();
    let err = atomic_write(&target, |w| w.write_all(b"x")).unwrap_err();
    assert!(matches!(err, WriteError::Io { .. }));
    assert_eq!(listing(&dir), ["sub"]);
    assert_eq!(listing(&target), ["keep"]);
}

#[test]
fn a_path_without_file_name_is_rejected() {
    let err = atomic_write("/", |w| w.write_all(b"x")).unwrap_err();
    assert!(matches!(err, WriteError::Io { .. }));
    assert!(err.to_string().contains("names no file"), "{err}");
}

#[test]
fn concurrent_writers_each_leave_a_complete_file() {
    let dir = scratch_dir("atomic_concurrent");
    let path = dir.join("shared.txt");
    let contents: Vec<Vec<u8>> = (0..8u8).map(|k| vec![b'a' + k; 100_000]).collect();
    std::thread::scope(|s| {
        for c in &contents {
            let path = &path;
            s.spawn(move || atomic_write(path, |w| w.write_all(c)).unwrap());
        }
    });
    let got = std::fs::read(&path).unwrap();
    assert!(
        contents.contains(&got),
        "the file is a mix of writers ({} bytes)",
        got.len()
    );
    assert_eq!(listing(&dir), ["shared.txt"]);
}
