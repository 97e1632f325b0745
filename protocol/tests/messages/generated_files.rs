//! The C header and the Python structures tracked in the repository are what the generator
//! writes from the Rust types today, and a C compiler sees the header's layout as Rust does.

use protocol::generate::{
    c_header, c_layout_program, python_wire, C_HEADER_PATH, PYTHON_WIRE_PATH,
};
use protocol::layout::layout_lines;
use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn assert_tracked_file_is(path: &str, generated: &str) {
    let tracked = std::fs::read_to_string(repo().join(path)).unwrap_or_else(|e| {
        panic!("{path}: {e} (generate it: cargo run -p protocol --bin dfav-header -- --write)")
    });
    assert!(
        tracked == generated,
        "{path} differs from what the Rust types give: regenerate it with `cargo run -p protocol --bin dfav-header -- --write`"
    );
}

#[test]
fn the_tracked_c_header_is_the_generated_one() {
    assert_tracked_file_is(C_HEADER_PATH, &c_header());
}

#[test]
fn the_tracked_python_structures_are_the_generated_ones() {
    assert_tracked_file_is(PYTHON_WIRE_PATH, &python_wire());
}

/// Compiles a program against include/dfav.h with the system C compiler (`cc`, or $CC) and
/// compares every size, alignment and offset it prints with Rust's. No compiler: the test fails.
#[test]
fn a_c_compiler_sees_the_rust_layout() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("c_layout");
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("layout.c");
    std::fs::write(&src, c_layout_program()).unwrap();
    let exe = dir.join("layout");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Werror", "-I"])
        .arg(repo().join("include"))
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run the C compiler `{cc}`: {e} (install gcc or set CC)")
        });
    assert!(
        built.status.success(),
        "{cc} failed on dfav.h:\n{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let out = Command::new(&exe).output().unwrap();
    assert!(out.status.success());
    let c_lines = String::from_utf8(out.stdout).unwrap();
    assert_eq!(c_lines, layout_lines());
    assert!(c_lines.contains("DfavCommand.u_m_cmd "), "{c_lines}");
}
