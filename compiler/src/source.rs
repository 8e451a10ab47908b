//! The files of a spec set, held in memory.
//!
//! The compiler core never touches the file system: the shells (CLI, build API, tests)
//! read files and hand their bytes to a [`SourceDb`]. Keeping bytes (not `String`) at the
//! door lets the lexer report invalid UTF-8 as a diagnostic instead of failing to load.

use codespan_reporting::files::{Error, Files, line_starts};

/// Index of a file in its [`SourceDb`].
pub type FileId = u32;

/// One source file: its display name and its text (invalid UTF-8 replaced by U+FFFD, so
/// that the rest of the file still gets lexed and checked).
#[derive(Debug)]
pub struct SourceFile {
    pub name: String,
    pub text: String,
    /// Byte offset of the first invalid UTF-8 sequence, if any. The text before it is the
    /// file's own, so the offset is the same in the bytes and in `text`, where the bad
    /// sequence is now one U+FFFD (3 bytes).
    pub invalid_utf8: Option<usize>,
    line_starts: Vec<usize>,
}

impl SourceFile {
    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, byte: usize) -> (usize, usize) {
        let line = self
            .line_starts
            .partition_point(|&s| s <= byte)
            .saturating_sub(1);
        let start = self.line_starts[line];
        let end = byte.min(self.text.len());
        let col = self
            .text
            .get(start..end)
            .map_or(end - start, |s| s.chars().count());
        (line + 1, col + 1)
    }
}

/// The spec set's files.
#[derive(Debug, Default)]
pub struct SourceDb {
    files: Vec<SourceFile>,
}

impl SourceDb {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file; returns its id. Invalid UTF-8 is replaced and remembered in
    /// [`SourceFile::invalid_utf8`], for the driver to report (E0001). Owned bytes that
    /// are valid UTF-8 become the text without a copy.
    pub fn add(&mut self, name: impl Into<String>, bytes: impl Into<Vec<u8>>) -> FileId {
        let (text, invalid_utf8) = match String::from_utf8(bytes.into()) {
            Ok(text) => (text, None),
            Err(e) => {
                let at = e.utf8_error().valid_up_to();
                (String::from_utf8_lossy(e.as_bytes()).into_owned(), Some(at))
            }
        };
        let line_starts = line_starts(&text).collect();
        self.files.push(SourceFile {
            name: name.into(),
            text,
            invalid_utf8,
            line_starts,
        });
        (self.files.len() - 1) as FileId
    }

    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id as usize]
    }

    pub fn len(&self) -> usize {
        self.files.len()
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    pub fn ids(&self) -> impl Iterator<Item = FileId> + '_ {
        (0..self.files.len()).map(|i| i as FileId)
    }

    /// The id of a file already loaded under that name.
    pub fn find(&self, name: &str) -> Option<FileId> {
        self.files
            .iter()
            .position(|f| f.name == name)
            .map(|i| i as FileId)
    }
}

impl<'a> Files<'a> for SourceDb {
    type FileId = FileId;
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, id: FileId) -> Result<&'a str, Error> {
        self.files
            .get(id as usize)
            .map(|f| f.name.as_str())
            .ok_or(Error::FileMissing)
    }

    fn source(&'a self, id: FileId) -> Result<&'a str, Error> {
        self.files
            .get(id as usize)
            .map(|f| f.text.as_str())
            .ok_or(Error::FileMissing)
    }

    fn line_index(&'a self, id: FileId, byte_index: usize) -> Result<usize, Error> {
        let file = self.files.get(id as usize).ok_or(Error::FileMissing)?;
        Ok(file
            .line_starts
            .partition_point(|&s| s <= byte_index)
            .saturating_sub(1))
    }

    fn line_range(
        &'a self,
        id: FileId,
        line_index: usize,
    ) -> Result<std::ops::Range<usize>, Error> {
        let file = self.files.get(id as usize).ok_or(Error::FileMissing)?;
        let start = *file
            .line_starts
            .get(line_index)
            .ok_or(Error::LineTooLarge {
                given: line_index,
                max: file.line_starts.len() - 1,
            })?;
        let end = file
            .line_starts
            .get(line_index + 1)
            .copied()
            .unwrap_or(file.text.len());
        Ok(start..end)
    }
}
