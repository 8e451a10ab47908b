//! The build-script API, on the prost-build model: name the specs, get a Rust module in
//! `OUT_DIR` to `include!`.
//!
//! ```no_run
//! // build.rs
//! fn main() -> Result<(), roarc::builder::BuildError> {
//!     roarc::Builder::new().spec_dir("specs").file_name("rover.rs").compile()?;
//!     Ok(())
//! }
//! // src/lib.rs
//! // pub mod rover { include!(concat!(env!("OUT_DIR"), "/rover.rs")); }
//! ```
//!
//! This is a shell around the IO-free core (like the CLI): it reads the spec files,
//! prints `cargo:rerun-if-changed` for every one of them (imports included) and for the
//! existing spec directories (a new file reruns the script), writes the module only
//! when its bytes change (so an unchanged spec does not rebuild the crate), handles the
//! specs' warnings as [`Warnings`] says (relayed as `cargo:warning`, dropped, or
//! refused), and on an error returns a [`BuildError`] whose text is the rendered
//! diagnostics and a one-line verdict. `BuildError`'s `Debug` is that text too, so
//! `fn main() -> Result<(), BuildError>` stops the build with a readable message.
//!
//! Files are named relative to the crate being built (`CARGO_MANIFEST_DIR`) when they
//! are under it, in the header and in the items' docs alike, so the generated text is
//! the same on every machine however the paths were given.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::codegen::{self, CodegenError, Header, RuntimePath};
use crate::diagnostics::render;
use crate::driver::{self, CheckOutcome, UnreadableRoot, fs};

/// Compiles a spec set into a Rust module at build time.
#[derive(Clone, Debug)]
pub struct Builder {
    paths: Vec<PathBuf>,
    out_dir: Option<PathBuf>,
    file_name: String,
    cargo_directives: bool,
    warnings: Warnings,
    runtime_path: String,
}

/// What the build does with the specs' warnings (errors always stop it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Warnings {
    /// Printed as `cargo:warning` lines, once per change of the specs (the default).
    #[default]
    Cargo,
    /// Not printed (`roarc check` still lists them); [`Generated::warnings`] has them.
    Quiet,
    /// Refused: a warning fails the build with its diagnostic, as an error does.
    Deny,
}

impl Default for Builder {
    fn default() -> Self {
        Builder::new()
    }
}

/// What a successful run produced.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The module's text.
    pub code: String,
    /// Every file read (roots, then imports), as named in diagnostics and the header.
    pub sources: Vec<PathBuf>,
    /// The warnings, rendered.
    pub warnings: Vec<String>,
}

impl Builder {
    /// No specs yet; output `roar.rs` in `OUT_DIR`, with cargo directives.
    pub fn new() -> Self {
        Builder {
            paths: Vec::new(),
            out_dir: None,
            file_name: "roar.rs".into(),
            cargo_directives: true,
            warnings: Warnings::Cargo,
            runtime_path: "::roar_runtime".into(),
        }
    }

    /// Adds a directory: every `.roar` file under it. A directory that does not exist is
    /// an empty spec set (a crate may start without specs); it is not watched, so a build
    /// sees it once it exists and something else reruns the script (`build.rs` changes).
    pub fn spec_dir(mut self, dir: impl AsRef<Path>) -> Self {
        self.paths.push(dir.as_ref().to_path_buf());
        self
    }

    /// Adds one spec file.
    pub fn spec_file(self, file: impl AsRef<Path>) -> Self {
        self.spec_dir(file)
    }

    /// Where the module goes; default: the `OUT_DIR` cargo gives build scripts.
    pub fn out_dir(mut self, dir: impl AsRef<Path>) -> Self {
        self.out_dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// The module's file name in the output directory; default `roar.rs`.
    pub fn file_name(mut self, name: &str) -> Self {
        self.file_name = name.to_string();
        self
    }

    /// Whether to print `cargo:` directives (on by default; off outside build scripts).
    pub fn cargo_directives(mut self, on: bool) -> Self {
        self.cargo_directives = on;
        self
    }

    /// What to do with the specs' warnings; default [`Warnings::Cargo`].
    pub fn warnings(mut self, warnings: Warnings) -> Self {
        self.warnings = warnings;
        self
    }

    /// The path the generated code reaches the runtime by; default `::roar_runtime`.
    /// For a crate that renames the dependency (`rt = { package = "roar-runtime" }`:
    /// `::rt`) or reaches it through a re-export (`crate::deps::roar`).
    pub fn runtime_path(mut self, path: &str) -> Self {
        self.runtime_path = path.to_string();
        self
    }

    /// Checks the specs and generates the module, writing nothing.
    pub fn generate(&self) -> Result<Generated, BuildError> {
        let runtime = RuntimePath::parse(&self.runtime_path).map_err(BuildError::Option)?;
        let existing: Vec<PathBuf> = self.paths.iter().filter(|p| p.exists()).cloned().collect();
        if self.cargo_directives {
            // A missing path is not watched: cargo would count it as changed on every
            // build and rebuild the crate each time.
            for p in &existing {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
        let files = fs::collect_spec_files(&existing).map_err(BuildError::Unreadable)?;
        let outcome =
            driver::check_spec_set(&files, &fs::FsLoader).map_err(BuildError::Unreadable)?;
        let sources: Vec<PathBuf> = outcome
            .db
            .ids()
            .map(|id| PathBuf::from(&outcome.db.get(id).name))
            .collect();
        if self.cargo_directives {
            for source in &sources {
                println!("cargo:rerun-if-changed={}", source.display());
            }
        }
        let warnings = rendered(&outcome, false);
        if self.warnings == Warnings::Deny && !warnings.is_empty() {
            return Err(BuildError::DeniedWarnings {
                rendered: warnings.concat(),
                warnings: warnings.len(),
            });
        }
        let manifest_dir = std::env::var_os("CARGO_MANIFEST_DIR").map(PathBuf::from);
        let names = display_names(&outcome, manifest_dir.as_deref());
        let code = generate_named(&outcome, &names, &runtime)?;
        Ok(Generated {
            code,
            sources,
            warnings,
        })
    }

    /// Generates the module and writes it to the output directory (only if its bytes
    /// changed); returns its path.
    pub fn compile(&self) -> Result<PathBuf, BuildError> {
        let out_dir = match &self.out_dir {
            Some(dir) => dir.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or(BuildError::NoOutDir)?,
        };
        let generated = self.generate()?;
        if self.cargo_directives {
            for directive in self.warning_directives(&generated) {
                println!("{directive}");
            }
        }
        let path = out_dir.join(&self.file_name);
        write_if_changed(&path, &generated.code)?;
        Ok(path)
    }

    /// The `cargo:warning=` lines [`Builder::compile`] prints for `generated`'s
    /// warnings: one per line of each rendered warning with [`Warnings::Cargo`], none
    /// otherwise.
    pub fn warning_directives(&self, generated: &Generated) -> Vec<String> {
        if self.warnings != Warnings::Cargo {
            return Vec::new();
        }
        generated
            .warnings
            .iter()
            .flat_map(|w| w.lines())
            .map(|line| format!("cargo:warning={line}"))
            .collect()
    }
}

/// The module for a checked spec set, over `::roar_runtime`, its files named as they
/// were loaded, or the error that stops the build: its rendered diagnostics when it has
/// errors. The CLI's `build` and the [`Builder`] share it.
pub fn generate_checked(outcome: &CheckOutcome) -> Result<String, BuildError> {
    let names = display_names(outcome, None);
    generate_named(outcome, &names, &RuntimePath::default())
}

/// The files of `outcome` as the generated text names them: relative to `base` when
/// under it (the crate being built), else as they were loaded.
fn display_names(outcome: &CheckOutcome, base: Option<&Path>) -> Vec<String> {
    outcome
        .db
        .ids()
        .map(|id| {
            let name = &outcome.db.get(id).name;
            base.and_then(|base| Path::new(name).strip_prefix(base).ok())
                .map_or_else(
                    || name.clone(),
                    |relative| relative.to_string_lossy().replace('\\', "/"),
                )
        })
        .collect()
}

/// [`generate_checked`] with the files named `names` and the runtime at `runtime`.
fn generate_named(
    outcome: &CheckOutcome,
    names: &[String],
    runtime: &RuntimePath,
) -> Result<String, BuildError> {
    if outcome.has_errors() {
        return Err(BuildError::Specs {
            rendered: rendered(outcome, true).concat(),
            errors: outcome.error_count(),
        });
    }
    let model = outcome
        .model
        .as_ref()
        .ok_or(BuildError::Codegen(CodegenError::Internal(
            "no model without an error".into(),
        )))?;
    let header = Header {
        sources: names,
        db: &outcome.db,
    };
    codegen::generate(model, &header, runtime).map_err(BuildError::Codegen)
}

/// The diagnostics of `outcome` rendered for people, errors or warnings.
fn rendered(outcome: &CheckOutcome, errors: bool) -> Vec<String> {
    outcome
        .diagnostics
        .iter()
        .filter(|d| d.is_error() == errors)
        .map(|d| render::to_string(&outcome.db, d))
        .collect()
}

/// Writes `text` to `path` unless the file already holds exactly it.
pub fn write_if_changed(path: &Path, text: &str) -> Result<(), BuildError> {
    if std::fs::read(path).is_ok_and(|old| old == text.as_bytes()) {
        return Ok(());
    }
    let io = |error| BuildError::Io {
        path: path.to_path_buf(),
        error,
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    let mut file = std::fs::File::create(path).map_err(io)?;
    file.write_all(text.as_bytes()).map_err(io)
}

/// Why a spec set could not be compiled.
pub enum BuildError {
    /// A spec file or directory that cannot be read.
    Unreadable(UnreadableRoot),
    /// The specs have errors: the rendered diagnostics.
    Specs {
        rendered: String,
        errors: usize,
    },
    /// The specs have warnings and the build denies them ([`Warnings::Deny`]).
    DeniedWarnings {
        rendered: String,
        warnings: usize,
    },
    /// An option of the [`Builder`] that cannot be used (a runtime path that is no path).
    Option(String),
    Codegen(CodegenError),
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Not run by cargo as a build script, and no output directory given.
    NoOutDir,
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::Unreadable(e) => write!(f, "roarc: {e}"),
            BuildError::Specs { rendered, errors } => {
                let plural = if *errors == 1 { "" } else { "s" };
                write!(
                    f,
                    "{rendered}roarc: {errors} error{plural} in the ROAR specs; nothing was generated"
                )
            }
            BuildError::DeniedWarnings { rendered, warnings } => {
                let plural = if *warnings == 1 { "" } else { "s" };
                write!(
                    f,
                    "{rendered}roarc: {warnings} warning{plural} in the ROAR specs, and the build \
                     denies warnings (`Warnings::Deny`); nothing was generated"
                )
            }
            BuildError::Option(e) => write!(f, "roarc: {e}"),
            BuildError::Codegen(e) => write!(f, "roarc: {e}"),
            BuildError::Io { path, error } => {
                write!(f, "roarc: cannot write `{}`: {error}", path.display())
            }
            BuildError::NoOutDir => {
                write!(
                    f,
                    "roarc: `OUT_DIR` is not set: run from a build script or give `out_dir`"
                )
            }
        }
    }
}

/// The same text as `Display`, so that a build script returning the error from `main`
/// prints the diagnostics, not a struct dump.
impl fmt::Debug for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl std::error::Error for BuildError {}
