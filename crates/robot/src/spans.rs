//! Where each value of a config file is: the document parsed a second time into toml's spanned
//! tree, so a check on a typed value can point at that value's own line (and quote it as
//! written) without every config field being wrapped in `toml::Spanned`.

use crate::toml_span::line_of;
use std::ops::Range;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// One step of a path into the document: a table key or an array index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Step<'a> {
    /// A key of a table (`loop`, `rate_hz`).
    Key(&'a str),
    /// An element of an array (`[[sensors]]` entry, an element of `window`).
    Item(usize),
}

/// The spanned tree of one config text.
pub(crate) struct SpanTree<'t> {
    text: &'t str,
    root: Option<Spanned<DeValue<'t>>>,
}

impl<'t> SpanTree<'t> {
    /// The tree of `text` (empty if it does not parse: every lookup then answers line 1).
    pub(crate) fn parse(text: &'t str) -> Self {
        let root = DeTable::parse(text).ok().map(|table| {
            let span = table.span();
            Spanned::new(span, DeValue::Table(table.into_inner()))
        });
        Self { text, root }
    }

    /// The value at `path`, if the file has it.
    pub(crate) fn get(&self, path: &[Step<'_>]) -> Option<&Spanned<DeValue<'t>>> {
        let mut node = self.root.as_ref()?;
        for step in path {
            node = match step {
                Step::Key(key) => node.get_ref().get(*key)?,
                Step::Item(i) => node.get_ref().get(*i)?,
            };
        }
        Some(node)
    }

    /// The span of the deepest value along `path` the file has (the value itself when it is
    /// there; the enclosing table when the key is absent).
    pub(crate) fn span(&self, path: &[Step<'_>]) -> Range<usize> {
        (0..=path.len())
            .rev()
            .find_map(|n| self.get(&path[..n]))
            .map_or(0..0, Spanned::span)
    }

    /// 1-based line of [`Self::span`].
    pub(crate) fn line(&self, path: &[Step<'_>]) -> usize {
        line_of(self.text, self.span(path).start)
    }

    /// The value at `path` as written in the file (shortened past 60 characters), if present.
    pub(crate) fn written(&self, path: &[Step<'_>]) -> Option<String> {
        let span = self.get(path)?.span();
        let raw = self.text.get(span)?.trim();
        let short: String = raw.chars().take(60).collect();
        Some(if short.len() < raw.len() {
            format!("{short}…")
        } else {
            short
        })
    }

    /// Number of elements of the array at `path` (`None`: absent or not an array).
    pub(crate) fn array_len(&self, path: &[Step<'_>]) -> Option<usize> {
        self.get(path)?.get_ref().as_array().map(|a| a.len())
    }
}

#[cfg(test)]
mod tests {
    use super::{SpanTree, Step};

    const TEXT: &str = "[loop]\nrate_hz = 1e9\n\n[[sensors]]\nname = \"a\"\n\n[[sensors]]\nname = \"b\"\nwindow = [1, 2, 3]\n";

    #[test]
    fn values_are_found_at_their_own_line_and_quoted_as_written() {
        let tree = SpanTree::parse(TEXT);
        let rate = [Step::Key("loop"), Step::Key("rate_hz")];
        assert_eq!(tree.line(&rate), 2);
        assert_eq!(tree.written(&rate).as_deref(), Some("1e9"));
        let window = [Step::Key("sensors"), Step::Item(1), Step::Key("window")];
        assert_eq!(tree.line(&window), 9);
        assert_eq!(tree.array_len(&window), Some(3));
        assert_eq!(tree.written(&window).as_deref(), Some("[1, 2, 3]"));
    }

    #[test]
    fn an_absent_key_points_at_its_table() {
        let tree = SpanTree::parse(TEXT);
        let absent = [Step::Key("sensors"), Step::Item(1), Step::Key("state")];
        assert_eq!(tree.line(&absent), 7);
        assert_eq!(tree.written(&absent), None);
        assert_eq!(SpanTree::parse("not = [toml").line(&absent), 1);
    }
}
