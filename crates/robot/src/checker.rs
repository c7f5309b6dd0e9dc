//! The context every config check runs in: the file's name and its spanned tree, so each check
//! states only the value, its path in the document and what is allowed, and gets back an error
//! with the file, the value's own line, the key and the value as written.

use super::range::Interval;
use super::spans::{SpanTree, Step};
use super::ConfigError;
use std::path::Path;

/// Checks values of one config file.
pub(crate) struct Checker<'a> {
    path: &'a Path,
    tree: SpanTree<'a>,
}

impl<'a> Checker<'a> {
    /// A checker of `text`, read from `path`.
    pub(crate) fn new(text: &'a str, path: &'a Path) -> Self {
        Self {
            path,
            tree: SpanTree::parse(text),
        }
    }

    /// The spanned tree (for lookups beyond numbers: array lengths).
    pub(crate) fn tree(&self) -> &SpanTree<'a> {
        &self.tree
    }

    /// `value` (at `at`, named `key`) must lie in `allowed`.
    pub(crate) fn number(
        &self,
        at: &[Step<'_>],
        key: &str,
        value: f64,
        allowed: Interval,
    ) -> Result<(), ConfigError> {
        if allowed.contains(value) {
            Ok(())
        } else {
            Err(self.out_of_range(at, key, value.to_string(), allowed.to_string()))
        }
    }

    /// [`Self::number`] for an optional key: absent is fine.
    pub(crate) fn optional(
        &self,
        at: &[Step<'_>],
        key: &str,
        value: Option<f64>,
        allowed: Interval,
    ) -> Result<(), ConfigError> {
        value.map_or(Ok(()), |v| self.number(at, key, v, allowed))
    }

    /// Every entry of the array `values` (at `at`, named `key`) must lie in `allowed`; an
    /// error names the entry (`key[i]`) and points at its line.
    pub(crate) fn entries(
        &self,
        at: &[Step<'_>],
        key: &str,
        values: &[f64],
        allowed: Interval,
    ) -> Result<(), ConfigError> {
        for (i, &v) in values.iter().enumerate() {
            let entry = [at, &[Step::Item(i)]].concat();
            self.number(&entry, &format!("{key}[{i}]"), v, allowed)?;
        }
        Ok(())
    }

    /// An array (at `at`, named `key`) of `len` entries must have between 1 and `max`.
    pub(crate) fn count(
        &self,
        at: &[Step<'_>],
        key: &str,
        len: usize,
        max: usize,
    ) -> Result<(), ConfigError> {
        if (1..=max).contains(&len) {
            Ok(())
        } else {
            Err(self.out_of_range(
                at,
                key,
                format!("{len} entries"),
                format!("between 1 and {max} entries"),
            ))
        }
    }

    /// The value at `at` (named `key`) is not allowed: `allowed` says what is. The value is
    /// quoted as written in the file, or as `fallback` when the file does not have it.
    pub(crate) fn out_of_range(
        &self,
        at: &[Step<'_>],
        key: &str,
        fallback: String,
        allowed: String,
    ) -> ConfigError {
        ConfigError::OutOfRange {
            path: self.path.to_path_buf(),
            line: self.tree.line(at),
            key: key.to_string(),
            value: self.tree.written(at).unwrap_or(fallback),
            allowed,
        }
    }

    /// The value at `at` (named `key`) cannot be used, for a reason beyond its own range
    /// (another key disagrees, a name is unknown): `message` says why.
    pub(crate) fn invalid(&self, at: &[Step<'_>], key: &str, message: String) -> ConfigError {
        ConfigError::Invalid {
            path: self.path.to_path_buf(),
            line: self.tree.line(at),
            key: key.to_string(),
            message,
        }
    }
}
