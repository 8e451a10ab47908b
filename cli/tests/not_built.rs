//! Built without the `zenoh` feature, `roar` says how to rebuild it and exits 2.

#![cfg(not(feature = "zenoh"))]

#[test]
fn roar_without_zenoh_says_how_to_rebuild() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_roar"))
        .arg("agents")
        .output()
        .expect("roar runs");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--features zenoh"), "{stderr}");
}
