//! What the rover's `build.rs` spends on `specs/` (issue 5, point 7; target 100 ms):
//! `roarc::Builder` exactly as `build.rs` calls it, on the checked-in `specs/`, from the
//! repository root (so the file names and the header are the build's).
//!
//! - `build/specs`: `Builder::compile` with its output in a scratch `OUT_DIR`: read the
//!   files, check, generate, format, compare with the file written by the previous
//!   iteration (unchanged bytes are not rewritten, as on every build after the first);
//! - `build/specs_first_write`: the same into a fresh directory each time, so the file
//!   is written (a clean build's run);
//! - `build/specs_check_only`: the check alone (`driver::check_spec_set`), to show what
//!   code generation adds.
//!
//! `build.rs` runs roarc compiled as a build-dependency of the dev profile (roarc at
//! opt-level 0, its dependencies at 2 through `[profile.dev.package."*"]`); run this
//! bench with `--profile dev` for that figure, and plainly for the release one. See
//! `compiler/BENCHMARKS.md`.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use roarc::driver::{self, fs};

/// The repository root: `specs/` and the names `build.rs` uses are relative to it.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn bench_build(c: &mut Criterion) {
    if let Err(e) = std::env::set_current_dir(root()) {
        panic!("the repository root: {e}");
    }
    let scratch = std::env::temp_dir().join(format!("roarc-bench-build-{}", std::process::id()));
    let builder = roarc::Builder::new()
        .spec_dir("specs")
        .file_name("rover.rs")
        .out_dir(&scratch)
        .cargo_directives(false);
    let first = builder.compile().expect("specs/ compiles");
    let lines = std::fs::read_to_string(&first)
        .map(|s| s.lines().count())
        .unwrap_or(0);
    eprintln!("build/specs: {} lines of Rust", lines);

    let mut group = c.benchmark_group("build");
    group.bench_function("specs", |b| {
        b.iter(|| black_box(builder.compile().expect("specs/ compiles")))
    });
    let mut fresh = 0u64;
    group.bench_function("specs_first_write", |b| {
        b.iter_batched(
            || {
                fresh += 1;
                scratch.join(format!("fresh-{fresh}"))
            },
            |dir| {
                builder
                    .clone()
                    .out_dir(&dir)
                    .compile()
                    .expect("specs/ compiles");
                // Dropped by criterion after the timing: the removal is not measured.
                RemovedOnDrop(dir)
            },
            BatchSize::PerIteration,
        )
    });
    let files = fs::collect_spec_files(&[PathBuf::from("specs")]).expect("specs/ is readable");
    group.bench_function("specs_check_only", |b| {
        b.iter(|| {
            black_box(driver::check_spec_set(black_box(&files), &fs::FsLoader).expect("readable"))
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&scratch);
}

/// A scratch output directory, removed when criterion drops the routine's output.
struct RemovedOnDrop(PathBuf);

impl Drop for RemovedOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

criterion_group!(benches, bench_build);
criterion_main!(benches);
