//! The `roarc` binary as a user runs it: exit codes, the directory walk, JSON lines and
//! colour. Each test writes its spec set into its own directory under cargo's test
//! scratch space (`CARGO_TARGET_TMPDIR`), so tests run in parallel without meeting.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A scratch directory for one test, emptied when the test starts.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("cli")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the scratch directory");
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("create the parent directory");
    }
    std::fs::write(&path, text).expect("write a spec file");
    path
}

fn roarc(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roarc"))
        .args(args)
        .current_dir(cwd)
        .env_remove("CLICOLOR_FORCE")
        .output()
        .expect("run roarc")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

const POS: &str =
    "struct point { double x, y; }\npos = agent {\n    readable = { point current; }\n}\n";

const LASER_OK: &str = "\
laser2D = agent {
    readable = { double range = 30.0; bool ready = false; }
}

start = task { post = {{ready == true}} }

power_up = recipe {
    Pre = {{failure == none}}
    Post = {{ready == true}}
    body = { set ready true }
}
";

/// `rang` on line 8, column 13 (1-based, in characters).
const LASER_TYPO: &str = "\
laser2D = agent {
    readable = { double range = 30.0; bool ready = false; }
}

start = task { post = {{ready == true}} }

power_up = recipe {
    Pre = {{rang > 0.0}}
    Post = {{ready == true}}
    body = { set ready true }
}
";

#[test]
fn a_clean_spec_set_exits_0_and_prints_nothing() {
    let dir = scratch("clean");
    write(&dir, "specs/laser2D.roar", LASER_OK);
    write(&dir, "specs/loc/pos.roar", POS);
    let out = roarc(&["check", "specs"], &dir);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert!(out.stdout.is_empty());
    assert_eq!(stderr(&out), "");
}

#[test]
fn an_error_exits_1_with_location_and_summary() {
    let dir = scratch("error");
    write(&dir, "specs/laser2D.roar", LASER_TYPO);
    let out = roarc(&["check", "specs/laser2D.roar"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("error[E0300]"), "stderr: {err}");
    assert!(err.contains("specs/laser2D.roar:8:13"), "stderr: {err}");
    assert!(err.contains("did you mean `range`?"), "stderr: {err}");
    assert_eq!(err.lines().last(), Some("error: 1 error"), "stderr: {err}");
}

#[test]
fn a_directory_is_walked_recursively_in_path_order() {
    let dir = scratch("walk");
    write(&dir, "specs/b/laser2D.roar", LASER_TYPO);
    write(
        &dir,
        "specs/a/stereo.roar",
        "stereo = agent {\n    readable = { doubel gain = 1.0; }\n}\n",
    );
    write(&dir, "specs/notes.txt", "not a spec: never read");
    let out = roarc(&["check", "specs"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    let a = err
        .find("specs/a/stereo.roar:2:18")
        .expect("the error in a/");
    let b = err
        .find("specs/b/laser2D.roar:8:13")
        .expect("the error in b/");
    assert!(a < b, "files must be reported in path order: {err}");
    assert_eq!(err.lines().last(), Some("error: 2 errors"), "stderr: {err}");
}

#[test]
fn warnings_alone_exit_0() {
    let dir = scratch("warnings");
    let spec = "laser2D = agent {\n    readable = { bool ready = false; }\n}\n\nstart = task { post = {{ready == true}} }\n";
    write(&dir, "laser2D.roar", spec);
    let out = roarc(&["check", "laser2D.roar"], &dir);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("warning[W0002]"), "stderr: {err}");
    assert!(
        err.lines()
            .last()
            .is_some_and(|l| l.starts_with("warning: ")),
        "stderr: {err}"
    );
}

#[test]
fn json_lines_carry_code_and_positions() {
    let dir = scratch("json");
    write(&dir, "laser2D.roar", LASER_TYPO);
    let out = roarc(&["check", "--message-format", "json", "laser2D.roar"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8(out.stdout).expect("UTF-8 JSON");
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is one JSON object"))
        .collect();
    assert_eq!(lines.len(), 1, "stdout: {stdout}");
    let d = &lines[0];
    assert_eq!(d["code"], "E0300");
    assert_eq!(d["severity"], "error");
    assert_eq!(d["file"], "laser2D.roar");
    assert_eq!(
        (d["line"].as_u64(), d["column"].as_u64()),
        (Some(8), Some(13))
    );
    assert_eq!(
        (d["end_line"].as_u64(), d["end_column"].as_u64()),
        (Some(8), Some(17))
    );
    assert!(d["message"].as_str().is_some_and(|m| m.contains("rang")));
    assert_eq!(d["labels"][0]["primary"], true);
    assert!(d["hint"].as_str().is_some_and(|h| h.contains("range")));
}

#[test]
fn a_missing_path_exits_2() {
    let dir = scratch("missing");
    let out = roarc(&["check", "no/such/specs"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no/such/specs"),
        "stderr: {}",
        stderr(&out)
    );
}

#[test]
fn a_directory_without_specs_exits_2() {
    let dir = scratch("empty");
    write(&dir, "specs/README.txt", "nothing here");
    let out = roarc(&["check", "specs"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no `.roar` file"),
        "stderr: {}",
        stderr(&out)
    );
}

#[test]
fn usage_errors_exit_2() {
    let dir = scratch("usage");
    assert_eq!(roarc(&["check"], &dir).status.code(), Some(2));
    assert_eq!(roarc(&["frobnicate"], &dir).status.code(), Some(2));
    assert_eq!(
        roarc(&["check", "--color", "sometimes", "x.roar"], &dir)
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn a_missing_import_is_a_diagnostic_not_an_io_error() {
    let dir = scratch("import");
    write(
        &dir,
        "nav.roar",
        "import \"shared/geometry.roar\";\n\nnav = agent { readable = { bool busy = false; } }\n",
    );
    let out = roarc(&["check", "nav.roar"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("error[E0202]") && err.contains("nav.roar:1:8"),
        "stderr: {err}"
    );
}

#[test]
fn no_colour_when_stderr_is_not_a_terminal() {
    let dir = scratch("colour");
    write(&dir, "laser2D.roar", LASER_TYPO);
    let plain = roarc(&["check", "laser2D.roar"], &dir);
    assert!(
        !plain.stderr.contains(&0x1b),
        "escape codes in: {}",
        stderr(&plain)
    );
    let never = roarc(&["check", "--color", "never", "laser2D.roar"], &dir);
    assert!(!never.stderr.contains(&0x1b));
    // The escape codes do appear when asked for, so the checks above can fail.
    let always = roarc(&["check", "--color", "always", "laser2D.roar"], &dir);
    assert!(
        always.stderr.contains(&0x1b),
        "no colour with --color always"
    );
}

/// On a terminal (a pseudo-terminal from util-linux's `script`, part of every Debian
/// base system), `auto` colours and `never` does not.
#[test]
fn colour_on_a_terminal_unless_told_never() {
    let dir = scratch("terminal");
    write(&dir, "laser2D.roar", LASER_TYPO);
    let on_a_terminal = |color: &str| {
        let command = format!(
            "{} check --color {color} laser2D.roar",
            env!("CARGO_BIN_EXE_roarc")
        );
        let out = Command::new("script")
            .args(["-qec", &command, "/dev/null"])
            .current_dir(&dir)
            .env_remove("NO_COLOR")
            .env("TERM", "xterm-256color")
            .output()
            .expect("run roarc under `script`");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let auto = on_a_terminal("auto");
    assert!(auto.contains("E0300"), "output: {auto}");
    assert!(auto.contains('\u{1b}'), "no colour on a terminal: {auto}");
    let never = on_a_terminal("never");
    assert!(
        never.contains("E0300") && !never.contains('\u{1b}'),
        "output: {never}"
    );
}
