//! Turning the byte spans toml reports into the line numbers error messages show.

/// 1-based line of byte `offset` in `text` (line 1 when the offset is out of range).
pub fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset).map_or(0, |s| s.matches('\n').count()) + 1
}
