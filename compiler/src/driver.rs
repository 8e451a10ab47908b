//! The driver: from the paths of a spec set to its diagnostics and typed model.
//!
//! It is the one place that knows the order of the phases (load, lex and parse each file,
//! follow its imports, then check the whole set), so that the CLI, the build API and the
//! tests all run the same pipeline. It does no IO itself: every byte comes through a
//! [`SourceLoader`], which the shells implement over the file system ([`fs::FsLoader`])
//! and the tests over a map of in-memory files. Imports are followed breadth-first, and a
//! file is loaded once however many files import it, keyed by the loader's canonical path.
//!
//! Files are parsed a breadth-first level at a time (the roots, then what they import,
//! ...), which lets [`CheckOptions::jobs`] threads parse the files of a level side by side:
//! parsing is most of the time of a check and needs nothing but its own file. File ids,
//! and so the order of the output, are assigned while loading, on one thread, so the
//! outcome is the same whatever the number of jobs.

use std::collections::BTreeSet;
use std::io;
use std::path::{Component, Path, PathBuf};

use crate::check;
use crate::diagnostics::{Code, Diagnostic, Diagnostics, Span};
use crate::model::Model;
use crate::source::{FileId, SourceDb};
use crate::syntax::{self, ast};

/// Where the driver gets the bytes of a file.
///
/// Any `Fn(&Path) -> io::Result<Vec<u8>>` is a loader whose canonical paths are the
/// lexically normalised ones ([`normalize`]), which suits in-memory file maps.
pub trait SourceLoader {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>>;

    /// The key under which a file is loaded once: two paths with the same canonical path
    /// are the same file.
    fn canonicalize(&self, path: &Path) -> io::Result<PathBuf> {
        Ok(normalize(path))
    }
}

impl<F: Fn(&Path) -> io::Result<Vec<u8>>> SourceLoader for F {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        self(path)
    }
}

/// A file of the set itself (not an import) that could not be read: a usage error, so
/// the shells stop rather than check half a set.
#[derive(Debug)]
pub struct UnreadableRoot {
    pub path: PathBuf,
    pub error: io::Error,
}

impl std::fmt::Display for UnreadableRoot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot read `{}`: {}", self.path.display(), self.error)
    }
}

impl std::error::Error for UnreadableRoot {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

/// What checking a spec set gives.
#[derive(Debug)]
pub struct CheckOutcome {
    /// Every file that was loaded, roots first in the order given, then imports in the
    /// order they were found.
    pub db: SourceDb,
    /// Sorted by file, then position.
    pub diagnostics: Vec<Diagnostic>,
    /// The typed model; `None` when there was an error.
    pub model: Option<Model>,
}

impl CheckOutcome {
    pub fn error_count(&self) -> usize {
        self.diagnostics.iter().filter(|d| d.is_error()).count()
    }

    pub fn warning_count(&self) -> usize {
        self.diagnostics.len() - self.error_count()
    }

    pub fn has_errors(&self) -> bool {
        self.error_count() > 0
    }
}

/// How to run a check.
#[derive(Clone, Copy, Debug)]
pub struct CheckOptions {
    /// How many threads parse files at the same time; 1 parses on the calling thread.
    /// The core does not ask the system for its parallelism (that reads the file
    /// system): a shell that wants it passes `std::thread::available_parallelism`.
    /// `roarc check` uses 1: on the team's shared 2-core machine, 2 jobs measured slower
    /// (`compiler/BENCHMARKS.md`).
    pub jobs: usize,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions { jobs: 1 }
    }
}

/// Loads the spec set made of `roots` (and whatever they import), parses every file and
/// checks the whole. Files are named in diagnostics by the path they were given under,
/// imports by the importing file's directory joined with the import's path.
pub fn check_spec_set(
    roots: &[PathBuf],
    loader: &impl SourceLoader,
) -> Result<CheckOutcome, UnreadableRoot> {
    check_spec_set_with(roots, loader, CheckOptions::default())
}

/// [`check_spec_set`] with options: the same outcome, however many jobs parse.
pub fn check_spec_set_with(
    roots: &[PathBuf],
    loader: &impl SourceLoader,
    options: CheckOptions,
) -> Result<CheckOutcome, UnreadableRoot> {
    let mut set = SpecSetLoader::new(loader);
    for root in roots {
        set.add_root(root)?;
    }
    Ok(set.run(options))
}

/// Checks one in-memory file on its own (imports cannot be followed: they are reported
/// as missing): for tests and tools that hold one spec in memory.
pub fn check_text(name: &str, bytes: &[u8]) -> CheckOutcome {
    let mut set = SpecSetLoader::new(&|_: &Path| -> io::Result<Vec<u8>> {
        Err(io::Error::new(io::ErrorKind::NotFound, "no file system"))
    });
    set.add_loaded(
        PathBuf::from(name),
        normalize(Path::new(name)),
        bytes.to_vec(),
    );
    set.run(CheckOptions::default())
}

/// What checking a goal against a spec set gives ([`check_goal_text`]).
#[derive(Debug)]
pub struct GoalOutcome {
    /// The spec set's files, then the goal's.
    pub db: SourceDb,
    /// The goal's file in [`GoalOutcome::db`].
    pub goal_file: FileId,
    /// Sorted by file, then position.
    pub diagnostics: Vec<Diagnostic>,
    /// The spec set's model and the typed goal; `None` when there was an error.
    pub checked: Option<(Model, crate::model::Expr)>,
}

impl GoalOutcome {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Parses and checks `goal` (one expression, named `goal_name` in diagnostics) against
/// the spec set of `specs` (each file's name and text, in memory): the `roar` command
/// line's check of a goal against the vocabulary a running system publishes, with the
/// same diagnostics as `roarc check`.
pub fn check_goal_text(specs: &[(String, String)], goal_name: &str, goal: &str) -> GoalOutcome {
    let mut db = SourceDb::new();
    let spec_files: Vec<FileId> = (specs.iter())
        .map(|(name, text)| db.add(name.as_str(), text.as_str()))
        .collect();
    let goal_file = db.add(goal_name, goal);
    let mut sink = Diagnostics::new();
    let spec_asts: Vec<ast::File> = (spec_files.iter())
        .map(|&file| syntax::parse(file, &db.get(file).text, &mut sink))
        .collect();
    let goal_ast = syntax::parse_goal(goal_file, &db.get(goal_file).text, &mut sink);
    let checked = if sink.has_errors() {
        None
    } else {
        check::check_goal(&spec_asts, &goal_ast, &mut sink)
    };
    GoalOutcome {
        db,
        goal_file,
        diagnostics: sink.into_sorted(),
        checked,
    }
}

/// The state of one run: the files loaded so far, with the path each was loaded from
/// (the base of its imports), and the syntax trees of those parsed so far.
struct SpecSetLoader<'l, L: SourceLoader + ?Sized> {
    loader: &'l L,
    db: SourceDb,
    paths: Vec<PathBuf>,
    diagnostics: Diagnostics,
    asts: Vec<ast::File>,
    loaded: BTreeSet<PathBuf>,
}

impl<'l, L: SourceLoader + ?Sized> SpecSetLoader<'l, L> {
    fn new(loader: &'l L) -> Self {
        SpecSetLoader {
            loader,
            db: SourceDb::new(),
            paths: Vec::new(),
            diagnostics: Diagnostics::new(),
            asts: Vec::new(),
            loaded: BTreeSet::new(),
        }
    }

    fn add_root(&mut self, path: &Path) -> Result<(), UnreadableRoot> {
        let unreadable = |error| UnreadableRoot {
            path: path.to_path_buf(),
            error,
        };
        let key = self.loader.canonicalize(path).map_err(unreadable)?;
        if self.loaded.contains(&key) {
            return Ok(());
        }
        let bytes = self.loader.read(path).map_err(unreadable)?;
        self.add_loaded(path.to_path_buf(), key, bytes);
        Ok(())
    }

    /// Adds a freshly read file (parsed later, with the rest of its level).
    fn add_loaded(&mut self, path: PathBuf, key: PathBuf, bytes: Vec<u8>) {
        self.loaded.insert(key);
        let file = self.db.add(path.display().to_string(), bytes);
        self.paths.push(path);
        let source = self.db.get(file);
        if let Some(offset) = source.invalid_utf8 {
            let bad = source.text[offset..]
                .chars()
                .next()
                .map_or(0, char::len_utf8);
            self.diagnostics.push(
                Diagnostic::new(
                    Code::InvalidUtf8,
                    "the file is not valid UTF-8",
                    Span::new(file, offset, offset + bad),
                    "invalid byte here",
                )
                .with_note("the rest of the file is checked with the bad bytes replaced"),
            );
        }
    }

    /// Parses level after level until no import brings a new file, then checks.
    fn run(mut self, options: CheckOptions) -> CheckOutcome {
        while self.asts.len() < self.db.len() {
            let level = self.asts.len()..self.db.len();
            for (ast, diagnostics) in parse_files(&self.db, level.clone(), options.jobs) {
                self.asts.push(ast);
                self.diagnostics.extend(diagnostics);
            }
            for file in level {
                self.follow_imports(file);
            }
        }
        self.check()
    }

    fn follow_imports(&mut self, file: usize) {
        let base = self.paths[file]
            .parent()
            .unwrap_or(Path::new(""))
            .to_path_buf();
        for (target, span) in imports_of(&self.asts[file]) {
            self.import(&normalize(&base.join(target)), span);
        }
    }

    fn import(&mut self, path: &Path, span: Span) {
        let loaded = self.loader.canonicalize(path).and_then(|key| {
            if self.loaded.contains(&key) {
                return Ok(None);
            }
            self.loader.read(path).map(|bytes| Some((key, bytes)))
        });
        match loaded {
            Ok(None) => {}
            Ok(Some((key, bytes))) => self.add_loaded(path.to_path_buf(), key, bytes),
            Err(error) => self.diagnostics.push(
                Diagnostic::new(
                    Code::ImportNotFound,
                    format!("cannot import `{}`", path.display()),
                    span,
                    match error.kind() {
                        io::ErrorKind::NotFound => "no such file".to_string(),
                        _ => error.to_string(),
                    },
                )
                .with_note("an import is resolved relative to the directory of the importing file"),
            ),
        }
    }

    fn check(mut self) -> CheckOutcome {
        let model = check::check(&self.asts, &mut self.diagnostics);
        let model = if self.diagnostics.has_errors() {
            None
        } else {
            model
        };
        CheckOutcome {
            db: self.db,
            diagnostics: self.diagnostics.into_sorted(),
            model,
        }
    }
}

type Parsed = (ast::File, Diagnostics);

fn parse_file(db: &SourceDb, file: FileId) -> Parsed {
    let mut diagnostics = Diagnostics::new();
    let ast = syntax::parse(file, &db.get(file).text, &mut diagnostics);
    (ast, diagnostics)
}

/// Parses the files of `level`, on up to `jobs` threads, and returns them in file order.
/// Thread `k` takes files `k`, `k + jobs`, ... so that big and small files spread evenly.
/// A thread the system refuses to start leaves its share to the calling thread.
fn parse_files(db: &SourceDb, level: std::ops::Range<usize>, jobs: usize) -> Vec<Parsed> {
    let files: Vec<FileId> = level.map(|f| f as FileId).collect();
    let jobs = jobs.clamp(1, files.len().max(1));
    if jobs == 1 {
        return files.iter().map(|&f| parse_file(db, f)).collect();
    }
    let share = |k: usize| -> Vec<(FileId, Parsed)> {
        let mine = files.iter().copied().skip(k).step_by(jobs);
        mine.map(|f| (f, parse_file(db, f))).collect()
    };
    let mut parsed = std::thread::scope(|scope| {
        let workers: Vec<_> = (1..jobs)
            .map(|k| {
                let worker = std::thread::Builder::new().spawn_scoped(scope, move || share(k));
                worker.map_err(|_| k)
            })
            .collect();
        let mut parsed = share(0);
        for worker in workers {
            match worker.map(|handle| handle.join()) {
                Ok(Ok(more)) => parsed.extend(more),
                // A panic in the parser is a bug: surface it as it would be without jobs.
                Ok(Err(panic)) => std::panic::resume_unwind(panic),
                Err(k) => parsed.extend(share(k)),
            }
        }
        parsed
    });
    parsed.sort_by_key(|(f, _)| *f);
    parsed.into_iter().map(|(_, p)| p).collect()
}

/// The imports of a file: the path as written and the span to report a missing file at.
fn imports_of(file: &ast::File) -> Vec<(String, Span)> {
    file.items
        .iter()
        .filter_map(|item| match &item.kind {
            ast::ItemKind::Import(import) => Some((import.path.clone(), import.path_span)),
            _ => None,
        })
        .collect()
}

/// `a/./b/../c` → `a/c`, without touching the file system. A `..` that would climb above
/// the start of a relative path is kept, so `../x` stays `../x`.
pub fn normalize(path: &Path) -> PathBuf {
    let mut out: Vec<Component<'_>> = Vec::new();
    for component in path.components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(component),
            },
            other => out.push(other),
        }
    }
    out.iter().collect()
}

/// The shells' half of the driver: reading spec sets from the file system. Kept apart
/// from the core above so that the core stays IO-free; the CLI and the build API share it.
pub mod fs {
    use std::io;
    use std::path::{Path, PathBuf};

    use super::SourceLoader;

    /// Reads files from the file system; a file is known by its real path (symbolic links
    /// resolved), so two routes to one file load it once.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct FsLoader;

    impl SourceLoader for FsLoader {
        fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
            std::fs::read(path)
        }

        fn canonicalize(&self, path: &Path) -> io::Result<PathBuf> {
            std::fs::canonicalize(path)
        }
    }

    /// The files of a spec set given on the command line: a directory stands for every
    /// `.roar` file under it (recursively, sorted by path so that output is stable), a
    /// file for itself. Fails on a path that does not exist or cannot be listed.
    pub fn collect_spec_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, super::UnreadableRoot> {
        let mut files = Vec::new();
        for path in paths {
            let unreadable = |error| super::UnreadableRoot {
                path: path.clone(),
                error,
            };
            if std::fs::metadata(path).map_err(unreadable)?.is_dir() {
                let mut found = Vec::new();
                walk(path, &mut found)?;
                found.sort();
                files.extend(found);
            } else {
                files.push(path.clone());
            }
        }
        Ok(files)
    }

    fn walk(dir: &Path, found: &mut Vec<PathBuf>) -> Result<(), super::UnreadableRoot> {
        let unreadable = |error| super::UnreadableRoot {
            path: dir.to_path_buf(),
            error,
        };
        for entry in std::fs::read_dir(dir).map_err(unreadable)? {
            let path = entry.map_err(unreadable)?.path();
            // `symlink_metadata` so that a link to a parent directory cannot loop the walk;
            // a link to a file still counts as a file.
            let kind = std::fs::symlink_metadata(&path)
                .map_err(unreadable)?
                .file_type();
            if kind.is_dir() {
                walk(&path, found)?;
            } else if path.extension().is_some_and(|e| e == "roar")
                && std::fs::metadata(&path).is_ok_and(|m| m.is_file())
            {
                found.push(path);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    /// An in-memory spec set: the loader the tests inject.
    fn memory(files: &[(&str, &str)]) -> impl Fn(&Path) -> io::Result<Vec<u8>> + use<> {
        let files: BTreeMap<PathBuf, Vec<u8>> = files
            .iter()
            .map(|(p, t)| (PathBuf::from(p), t.as_bytes().to_vec()))
            .collect();
        move |path: &Path| {
            files
                .get(path)
                .cloned()
                .ok_or_else(|| io::Error::from(io::ErrorKind::NotFound))
        }
    }

    fn names(outcome: &CheckOutcome) -> Vec<&str> {
        outcome
            .db
            .ids()
            .map(|id| outcome.db.get(id).name.as_str())
            .collect()
    }

    const GEOMETRY: &str = "struct point { double x, y; }\n";

    #[test]
    fn imports_are_relative_to_the_importing_file_and_loaded_once() {
        let loader = memory(&[
            (
                "specs/pos.roar",
                "import \"../domain/geo.roar\";\npos = agent { readable = { point current; } }\n",
            ),
            (
                "specs/nav/nav.roar",
                "import \"../../domain/geo.roar\";\nimport \"../../domain/./geo.roar\";\nnav = agent { readable = { point goal; } }\n",
            ),
            ("domain/geo.roar", GEOMETRY),
        ]);
        let roots = [
            PathBuf::from("specs/pos.roar"),
            PathBuf::from("specs/nav/nav.roar"),
        ];
        let outcome = check_spec_set(&roots, &loader).expect("readable roots");
        assert_eq!(
            names(&outcome),
            ["specs/pos.roar", "specs/nav/nav.roar", "domain/geo.roar"]
        );
        assert!(outcome.diagnostics.is_empty(), "{:?}", outcome.diagnostics);
        assert!(outcome.model.is_some());
    }

    #[test]
    fn a_root_given_twice_or_also_imported_is_loaded_once() {
        let loader = memory(&[
            (
                "a.roar",
                "import \"geo.roar\";\npos = agent { readable = { point current; } }\n",
            ),
            ("geo.roar", GEOMETRY),
        ]);
        let roots = ["a.roar", "geo.roar", "./a.roar"].map(PathBuf::from);
        let outcome = check_spec_set(&roots, &loader).expect("readable roots");
        assert_eq!(names(&outcome), ["a.roar", "geo.roar"]);
        assert!(!outcome.has_errors());
    }

    #[test]
    fn a_missing_import_is_e0202_at_the_import_path() {
        let text = "import \"maps/terrain.roar\";\npos = agent { readable = { double x; } }\n";
        let loader = memory(&[("specs/pos.roar", text)]);
        let outcome = check_spec_set(&[PathBuf::from("specs/pos.roar")], &loader).expect("root");
        let d = &outcome.diagnostics[0];
        assert_eq!(d.code, Code::ImportNotFound);
        assert_eq!(&text[d.primary.span.range()], "\"maps/terrain.roar\"");
        assert!(
            d.message.contains("specs/maps/terrain.roar"),
            "{}",
            d.message
        );
        assert!(outcome.model.is_none());
    }

    #[test]
    fn an_unreadable_root_is_an_error_of_the_shell() {
        let loader = memory(&[]);
        let err = check_spec_set(&[PathBuf::from("nowhere.roar")], &loader).expect_err("no file");
        assert_eq!(err.path, PathBuf::from("nowhere.roar"));
        assert_eq!(err.error.kind(), io::ErrorKind::NotFound);
    }

    #[test]
    fn invalid_utf8_is_e0001_at_the_first_bad_byte_and_the_rest_is_checked() {
        let mut bytes = b"// gr\xfcn\n".to_vec();
        bytes.extend_from_slice(b"pos = agent { readable = { pointt current; } }\n");
        let outcome = check_text("pos.roar", &bytes);
        let codes: Vec<Code> = outcome.diagnostics.iter().map(|d| d.code).collect();
        assert_eq!(codes, [Code::InvalidUtf8, Code::UnknownType]);
        let bad = outcome.diagnostics[0].primary.span;
        assert_eq!((bad.start, bad.end), (5, 5 + '\u{fffd}'.len_utf8() as u32));
    }

    #[test]
    fn diagnostics_are_sorted_by_file_then_position() {
        let loader = memory(&[
            ("b.roar", "laser = agent { readable = { doubel range; } }\n"),
            (
                "a.roar",
                "stereo = agent { readable = { intt a; boool b; } }\n",
            ),
        ]);
        let outcome =
            check_spec_set(&["b.roar", "a.roar"].map(PathBuf::from), &loader).expect("roots");
        let at: Vec<(FileId, u32)> = outcome
            .diagnostics
            .iter()
            .map(|d| (d.primary.span.file, d.primary.span.start))
            .collect();
        let mut sorted = at.clone();
        sorted.sort();
        assert_eq!(at, sorted);
        assert_eq!(at.len(), 3);
    }

    #[test]
    fn parsing_on_several_threads_gives_the_same_outcome() {
        let mut files = vec![("domain/geo.roar".to_string(), GEOMETRY.to_string())];
        for i in 0..7 {
            let text = format!(
                "import \"../domain/geo.roar\";\nimport \"../domain/extra{i}.roar\";\n\
                 laser{i} = agent {{ readable = {{ point nearest; doubel range{i}; }} }}\n"
            );
            files.push((format!("specs/laser{i}.roar"), text));
            if i % 2 == 0 {
                files.push((
                    format!("domain/extra{i}.roar"),
                    format!("struct cell{i} {{ intt x; }}\n"),
                ));
            }
        }
        let pairs: Vec<(&str, &str)> = files
            .iter()
            .map(|(p, t)| (p.as_str(), t.as_str()))
            .collect();
        let loader = memory(&pairs);
        let roots: Vec<PathBuf> = (0..7)
            .map(|i| PathBuf::from(format!("specs/laser{i}.roar")))
            .collect();
        let run =
            |jobs| check_spec_set_with(&roots, &loader, CheckOptions { jobs }).expect("roots");
        let one = run(1);
        assert!(one.diagnostics.len() > 10, "{:?}", one.diagnostics);
        for jobs in [2, 3, 16] {
            let many = run(jobs);
            assert_eq!(names(&many), names(&one), "jobs = {jobs}");
            assert_eq!(many.diagnostics, one.diagnostics, "jobs = {jobs}");
        }
    }

    #[test]
    fn normalize_removes_dots_without_climbing_out() {
        assert_eq!(
            normalize(Path::new("a/./b/../c.roar")),
            PathBuf::from("a/c.roar")
        );
        assert_eq!(
            normalize(Path::new("../x.roar")),
            PathBuf::from("../x.roar")
        );
        assert_eq!(
            normalize(Path::new("a/../../x.roar")),
            PathBuf::from("../x.roar")
        );
        assert_eq!(normalize(Path::new("/../x.roar")), PathBuf::from("/x.roar"));
    }
}
