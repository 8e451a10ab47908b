//! The syntax layer: `.roar` text to an [`ast::File`].

pub mod ast;
